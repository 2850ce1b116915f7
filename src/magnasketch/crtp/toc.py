"""The virtual Crazyflie's log and parameter tables of contents (TOC) and their values.

Log variables are read from the vehicle's telemetry, converted from the board frame to the world
(positioning) frame the way a real drone reports them. Type ids follow cflib's tables
(log: 0x01 uint8, 0x02 uint16, 0x07 float; param: 0x08 uint8, 0x09 uint16, 0x06 float, flags 0x40
read-only and 0x10 extended type, which cflib then asks for: persistent). The parameters are the
firmware's (:data:`magnasketch.firmware.params.PARAM_SPECS`) and ``sim.virtual``.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from magnasketch.board import BoardPose
from magnasketch.firmware.params import PARAM_SPECS
from magnasketch.model.attitude import euler_deg_xyzw

if TYPE_CHECKING:
    from magnasketch.firmware.interface import Vehicle

LOG_FLOAT, LOG_UINT16, LOG_UINT8, LOG_FP16 = 0x07, 0x02, 0x01, 0x08
LOG_PACK = {0x01: "<B", 0x02: "<H", 0x03: "<L", 0x04: "<b", 0x05: "<h", 0x06: "<i",
            0x07: "<f", 0x08: "<e"}  # fmt: skip

LOG_VARS: list[tuple[str, int]] = [
    *((f"stateEstimate.{a}", LOG_FLOAT) for a in ("x", "y", "z", "vx", "vy", "vz")),
    *((f"stateEstimate.{a}", LOG_FLOAT) for a in ("qx", "qy", "qz", "qw")),
    *((f"stabilizer.{a}", LOG_FLOAT) for a in ("roll", "pitch", "yaw")),
    *((f"kalman.varP{a}", LOG_FLOAT) for a in ("X", "Y", "Z")),
    *((f"kalman.var{a}", LOG_FLOAT) for a in ("X", "Y", "Z")),
    ("lighthouse.status", LOG_UINT8),
    ("lighthouse.bsActive", LOG_UINT16),
    ("supervisor.info", LOG_UINT16),
    ("pm.vbat", LOG_FLOAT),
    *((f"motor.m{i}", LOG_UINT16) for i in (1, 2, 3, 4)),
    ("sim.airborne", LOG_UINT8),
    *((f"sim.tip{a}", LOG_FLOAT) for a in "XYZ"),
    ("sim.normalF", LOG_FLOAT),
    ("sim.ink", LOG_UINT8),
    *((f"sim.true{a}", LOG_FLOAT) for a in "XYZ"),
    *((f"sim.trueQ{a}", LOG_FP16) for a in ("w", "x", "y", "z")),
]
"""Stock firmware variables, then ``sim.*``: ground truth only a virtual drone can report."""

PARAM_UINT8, PARAM_UINT16, PARAM_FLOAT, PARAM_RO, PARAM_EXTENDED = 0x08, 0x09, 0x06, 0x40, 0x10
PARAM_PACK = {0x08: "<B", 0x09: "<H", 0x0A: "<L", 0x00: "<b", 0x01: "<h", 0x02: "<i",
              0x06: "<f", 0x07: "<d", 0x05: "<e"}  # fmt: skip
PARAM_CTYPE = {"uint8": PARAM_UINT8, "uint16": PARAM_UINT16, "uint32": 0x0A, "float": PARAM_FLOAT}
EXTENDED_PERSISTENT = 0x01
"""The extended type of a persistent parameter (cflib's ``ParamTocElement.EXTENDED_PERSISTENT``)."""


@dataclass(frozen=True)
class ParamVar:
    """A parameter: ``group.name``, cflib type id, read-only, whether the vehicle owns it, and
    whether it is persistent (announced with the extended-type flag)."""

    name: str
    ctype: int
    readonly: bool = False
    vehicle: bool = True
    persistent: bool = False

    @property
    def type_byte(self) -> int:
        """The TOC item's type byte: type id and flags."""
        return (
            self.ctype
            | (PARAM_RO if self.readonly else 0)
            | (PARAM_EXTENDED if self.persistent else 0)
        )


PARAM_VARS: list[ParamVar] = [
    *(ParamVar(p.name, PARAM_CTYPE[p.ctype], p.readonly, True, p.persistent) for p in PARAM_SPECS),
    ParamVar("sim.virtual", PARAM_UINT8, readonly=True, vehicle=False),
]
"""The firmware's parameters, then ``sim.virtual`` (1: the drone is the simulator)."""

LH_STATUS_DEFAULT, LH_BS_ACTIVE_DEFAULT = 2, 0b11
"""Lighthouse deck status (2: estimating) and active base stations when the vehicle reports none."""


CMD_TOC_ITEM_V2, CMD_TOC_INFO_V2 = 2, 3


def toc_reply(port: int, srv: Any, data: bytes, entries: list[bytes]) -> None:
    """Answer a TOC request (v2: info, or one item by its 16-bit id) on ``port`` channel 0."""
    if not data:
        return
    if data[0] == CMD_TOC_INFO_V2:
        names = [e.hex() for e in entries]
        info = struct.pack("<BHIBB", CMD_TOC_INFO_V2, len(entries), toc_crc(names), 16, 128)
        srv.send(port, 0, info)
    elif data[0] == CMD_TOC_ITEM_V2 and len(data) >= 3:
        idx = data[1] | (data[2] << 8)
        if idx < len(entries):
            srv.send(port, 0, bytes([CMD_TOC_ITEM_V2, data[1], data[2]]) + entries[idx])


def toc_crc(names: list[str]) -> int:
    """A CRC identifying a TOC (cflib caches TOCs by it)."""
    return zlib.crc32("\n".join(names).encode()) & 0xFFFFFFFF


def toc_entry(name: str, type_byte: int) -> bytes:
    """The ``type, group\\0name\\0`` part of a TOC item reply."""
    group, var = name.split(".", 1)
    return bytes([type_byte]) + group.encode() + b"\0" + var.encode() + b"\0"


def pack_value(pack: str, value: float) -> bytes:
    """``value`` packed with a struct format (integers rounded and clamped to the type)."""
    if pack in ("<f", "<d", "<e"):
        return struct.pack(pack, float(value))
    bits = struct.calcsize(pack) * 8
    signed = pack[1].islower()
    lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    v = 0 if not math.isfinite(value) else int(round(value))
    return struct.pack(pack, min(max(v, lo), hi))


def log_values(vehicle: Vehicle, board: BoardPose, airborne: bool) -> dict[str, float]:
    """Every log variable's current value, world frame (as a real drone would report it)."""
    e = vehicle.estimate()
    pos_b = np.array([e["stateEstimate.x"], e["stateEstimate.y"], e["stateEstimate.z"]])
    vel_b = np.array([e.get(f"stateEstimate.v{a}", 0.0) for a in "xyz"])
    q_b = np.array([e.get(f"stateEstimate.q{a}", 1.0 if a == "w" else 0.0) for a in "xyzw"])
    pos, q = board.pos_to_world(pos_b), board.quat_to_world(q_b)
    vel = board.vec_to_world(vel_b, at_board=pos_b)
    x, y, z, w = q
    roll, pitch, yaw = euler_deg_xyzw(q)
    motors = np.asarray(vehicle.motors(), float) * 65535.0
    out = {
        "stateEstimate.x": pos[0], "stateEstimate.y": pos[1], "stateEstimate.z": pos[2],
        "stateEstimate.vx": vel[0], "stateEstimate.vy": vel[1], "stateEstimate.vz": vel[2],
        "stateEstimate.qx": x, "stateEstimate.qy": y, "stateEstimate.qz": z, "stateEstimate.qw": w,
        "stabilizer.roll": roll, "stabilizer.pitch": -pitch, "stabilizer.yaw": yaw,
        "pm.vbat": e.get("pm.vbat", math.nan), "sim.airborne": float(airborne),
    }  # fmt: skip
    for a in "XYZ":
        out[f"kalman.varP{a}"] = e.get(f"kalman.varP{a}", 0.0)
        out[f"kalman.var{a}"] = e.get(f"kalman.var{a}", out[f"kalman.varP{a}"])
    out["lighthouse.status"] = e.get("lighthouse.status", LH_STATUS_DEFAULT)
    out["lighthouse.bsActive"] = e.get("lighthouse.bsActive", LH_BS_ACTIVE_DEFAULT)
    out["supervisor.info"] = vehicle.supervisor_info()
    out.update(_truth(vehicle, board))
    for i in range(4):
        out[f"motor.m{i + 1}"] = motors[i]
    return {k: float(v) for k, v in out.items()}


def _truth(vehicle: Vehicle, board: BoardPose) -> dict[str, float]:
    """The ``sim.*`` values, world frame: stylus tip, normal force, inking, true pose."""
    c = vehicle.contact()
    tip = board.pos_to_world(np.asarray(c["tip"], float))
    x = np.asarray(vehicle.true_state(), float)
    pos = board.pos_to_world(x[0:3])
    qw = board.quat_to_world(np.array([x[4], x[5], x[6], x[3]]))
    out = {f"sim.tip{a}": float(v) for a, v in zip("XYZ", tip, strict=True)}
    out |= {f"sim.true{a}": float(v) for a, v in zip("XYZ", pos, strict=True)}
    out |= {"sim.trueQw": qw[3], "sim.trueQx": qw[0], "sim.trueQy": qw[1], "sim.trueQz": qw[2]}
    out |= {"sim.normalF": float(c["normal_force_N"]), "sim.ink": float(bool(c["inking"]))}
    return out
