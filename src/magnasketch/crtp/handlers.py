"""Commander and supervisor ports of the virtual Crazyflie: setpoints, notify-stop, high-level
commander, arming and emergency stops.

Formats (from cflib's commander.py / high_level_commander.py / supervisor.py and the firmware's
``crtp_commander_generic.c``): legacy RPYT ``<fffH`` on port 3 (roll, pitch, yaw, thrust with the
``flightmode.*`` modes and the thrust lock: :mod:`magnasketch.firmware.rpyt`); generic commander
port 7 channel 0, a type byte then the payload, exactly the firmware's size (the firmware asserts
on it; here a packet of the wrong size is recorded as ``malformed`` and ignored): stop (0, any
payload), velocity world (8, and legacy 1 with the yaw rate negated, ``<ffff`` vx vy vz m/s world,
yaw rate deg/s), z-distance (9, legacy 2: roll, pitch deg, yaw rate, z m), alt-hold (4: roll,
pitch, yaw rate, vz), hover (10, legacy 5: body-frame vx, vy m/s, yaw rate, z m), full state (6,
``<hhhhhhhhhIhhh``), position (7, ``<ffff`` x y z m, yaw deg; at least 16 bytes: the firmware does
not check). An unknown type is the firmware's zeroed setpoint: motors off (recorded as ``stop``).
CPPM (3, ``9 + 2 n_aux`` bytes) and manual (11, ``<fffHB``): :mod:`magnasketch.firmware.rpyt`.
Channel 1 meta: notify-stop ``<BI``. High-level port 8: :mod:`magnasketch.crtp.highlevel`.
Supervisor port 9: channel 0 queries ``[cmd]`` (0x01-0x0B one bit ``[0x80|cmd, bit]``, 0x0C the
whole ``supervisor.info`` ``[0x8C, uint16]``), channel 1 commands (arm ``[0x01, do_arm]`` ->
``[0x81, success, is_armed]``, crash recovery ``[0x02]`` -> ``[0x82, success, recovered]``,
emergency stop ``[0x03]``, its watchdog ``[0x04]`` -> ``[0x80|cmd]``); the localization port's
legacy emergency stop (6, channel 1, ``[3]`` and watchdog ``[4]``). World-frame values become
board-frame vehicle calls here (body-frame velocities, attitude angles and rates stay as they are).
Every vehicle takes the generic ``setpoint`` call (the :class:`Vehicle` contract).
"""

from __future__ import annotations

import logging
import math
import struct
from typing import TYPE_CHECKING

import numpy as np

from magnasketch.crtp import codec
from magnasketch.crtp.highlevel import HighLevelHandler
from magnasketch.crtp.record import Received
from magnasketch.firmware import commander as fc
from magnasketch.firmware import rpyt
from magnasketch.firmware.interface import RadioInterface
from magnasketch.firmware.supervisor import IS_ARMED

if TYPE_CHECKING:
    from magnasketch.crtp.server import VirtualCrazyflieServer

_log = logging.getLogger(__name__)
LOC_EMERGENCY_STOP, LOC_EMERGENCY_STOP_WATCHDOG = 3, 4
SUP_GET_STATE_BITFIELD = 0x0C
SUP_ARM, SUP_RECOVER, SUP_EMERGENCY_STOP, SUP_EMERGENCY_STOP_WATCHDOG = 1, 2, 3, 4
(T_LEGACY_VELOCITY, T_LEGACY_ZDISTANCE, T_CPPM, T_ALTHOLD, T_LEGACY_HOVER) = (1, 2, 3, 4, 5)
T_VELOCITY_WORLD, T_ZDISTANCE, T_HOVER, T_MANUAL = 8, 9, 10, 11
FOUR_FLOATS = 16
FULL_STATE_BYTES = struct.calcsize(codec.FULL_STATE_FMT) - 1
_FOUR_FLOAT_TYPES = {
    T_LEGACY_VELOCITY: fc.VELOCITY_WORLD, T_VELOCITY_WORLD: fc.VELOCITY_WORLD,
    T_LEGACY_ZDISTANCE: fc.ZDISTANCE, T_ZDISTANCE: fc.ZDISTANCE, T_ALTHOLD: fc.ALTHOLD,
    T_LEGACY_HOVER: fc.HOVER, T_HOVER: fc.HOVER,
}  # fmt: skip


class CommandHandler:
    """Decode commander packets, record them, and drive the vehicle."""

    def __init__(self, srv: VirtualCrazyflieServer) -> None:
        self.srv = srv
        self.high_level = HighLevelHandler(self)
        self._rpyt_decoder = rpyt.RpytDecoder()

    def note(self, kind: str, args: tuple) -> None:
        """Record a command (with whether the drone is airborne right now)."""
        s = self.srv
        s.record.add(Received(s.sim_time(), kind, args, s.airborne()))

    def handle(self, port: int, ch: int, data: bytes) -> None:
        """One packet on a commander-like port. A packet the decoders trip over is recorded as
        ``error`` (and logged): the receive thread must keep answering."""
        try:
            with np.errstate(all="ignore"):  # NaN / inf values are the sender's to send
                self._handle(port, ch, bytes(data))
        except Exception as e:  # noqa: BLE001 - any bad packet: record it, keep serving
            _log.warning("commander packet on port %d channel %d failed: %r", port, ch, e)
            self.note("error", (port, ch, repr(e)))

    def _handle(self, port: int, ch: int, data: bytes) -> None:
        with self.srv._lock:
            if port == 0x3 and ch == 0 and len(data) >= 14:
                self._rpyt(data)
            elif port == 0x7 and ch == 0 and data:
                self._generic(data)
            elif port == 0x7 and ch == 1 and data[:1] == b"\0":
                if len(data) != 5:
                    self.note("malformed", (0x7, 1, 0, len(data)))
                    return
                (ms,) = struct.unpack("<I", bytes(data[1:5]))
                self.note("notify_stop", (ms,))
                self.srv.vehicle.notify_setpoint_stop(ms)
            elif port == 0x8 and data:
                self.high_level.handle(data)
            elif port == 0x6 and ch == 1 and data[:1] == bytes([LOC_EMERGENCY_STOP]):
                self.emergency_stop()
            elif port == 0x6 and ch == 1 and data[:1] == bytes([LOC_EMERGENCY_STOP_WATCHDOG]):
                self.emergency_stop_watchdog()
            else:
                self.note("unsupported", (port, ch, *data[:4]))

    def _rpyt(self, data: bytes) -> None:
        """A legacy RPYT setpoint, decoded with the drone's ``flightmode.*`` parameters
        (:mod:`magnasketch.firmware.rpyt`)."""
        values = struct.unpack("<fffH", bytes(data[:14]))
        if self._dropped():
            return
        vehicle = self.srv.vehicle
        commander = vehicle.commander if isinstance(vehicle, RadioInterface) else None
        priority = commander.priority if commander is not None else fc.PRIO_CRTP
        sp = self._rpyt_decoder.decode(values, vehicle.get_param, priority)
        if sp is None:  # carefree yaw mode: the firmware's ASSERT stops it (motors off, locked)
            self.note("unsupported", ("rpyt", "carefree", *values))
            vehicle.emergency_stop()
            return
        if sp.modes[2] == fc.OFF and sp.thrust == 0:
            self.note("rpyt_zero", tuple(float(v) for v in values))  # motors off (close_link)
        else:
            self.note("rpyt", tuple(float(v) for v in values))
        self._to_board(sp)
        vehicle.setpoint(sp)

    def _to_board(self, sp: fc.Setpoint) -> None:
        """A decoded setpoint's world-frame values in the board frame (positions the decoder
        leaves at zero are zero in the world frame; body-frame values stay)."""
        board = self.srv.board
        sp.pos = board.pos_to_board(np.asarray(sp.pos, float))
        if not sp.velocity_body:
            sp.vel = board.vec_to_board(np.asarray(sp.vel, float))
        if sp.modes[5] == fc.ABS:
            sp.yaw = float(board.yaw_to_board(sp.yaw))

    def _dropped(self) -> bool:
        """A streamed setpoint lost to the ``drop`` fault."""
        srv = self.srv
        if srv.drop > 0 and srv._rng.random() < srv.drop:
            srv.dropped += 1
            return True
        return False

    def _generic(self, data: bytes) -> None:
        vehicle, board = self.srv.vehicle, self.srv.board
        kind, body = data[0], bytes(data[1:])
        if kind == codec.TYPE_STOP:
            self.note("stop", ())
            vehicle.setpoint_stop()
        elif kind == codec.TYPE_FULL_STATE:
            if len(body) != FULL_STATE_BYTES:
                self.note("malformed", (0x7, 0, kind, len(body)))
                return
            if self._dropped():
                return
            pos, vel, acc, q, rates = codec.decode_full_state(data)
            pos_b = board.pos_to_board(pos)
            self.note("full_state", tuple(float(x) for x in pos))
            vel_b, acc_b = board.vec_to_board(np.stack([vel, acc]), at_board=pos_b)
            vehicle.setpoint_full_state(pos_b, vel_b, acc_b, board.quat_to_board(q), rates)
        elif kind == codec.TYPE_POSITION:
            if len(body) < FOUR_FLOATS:
                self.note("malformed", (0x7, 0, kind, len(body)))
                return
            x, y, z, yaw_deg = struct.unpack("<ffff", body[:FOUR_FLOATS])
            pos_b = board.pos_to_board(np.array([x, y, z]))
            self.note("position", (x, y, z, yaw_deg))
            yaw_b = math.degrees(board.yaw_to_board(math.radians(yaw_deg)))
            vehicle.setpoint_position(float(pos_b[0]), float(pos_b[1]), float(pos_b[2]), yaw_b)
        elif kind in _FOUR_FLOAT_TYPES:
            if len(body) != FOUR_FLOATS:
                self.note("malformed", (0x7, 0, kind, len(body)))
                return
            self._four_floats(kind, struct.unpack("<ffff", body))
        elif kind == T_MANUAL or kind == T_CPPM:
            size = rpyt.MANUAL_BYTES if kind == T_MANUAL else rpyt.cppm_size(body)
            if len(body) != size or (kind == T_CPPM and body[0] & 0x0F > rpyt.MAX_AUX_RC_CHANNELS):
                self.note("malformed", (0x7, 0, kind, len(body)))
                return
            if self._dropped():
                return
            sp = rpyt.manual(body) if kind == T_MANUAL else rpyt.cppm(body)
            self.note(sp.kind, (sp.thrust, *sp.attitude_deg))
            vehicle.setpoint(sp)
        else:  # the firmware decodes an unknown type as its zeroed setpoint: motors off
            self.note("stop", ("unknown type", kind))
            vehicle.setpoint_stop()

    def _four_floats(self, kind: int, v: tuple[float, float, float, float]) -> None:
        """Velocity world, z-distance, alt-hold and hover setpoints (and their legacy types)."""
        vehicle, board = self.srv.vehicle, self.srv.board
        name, a, b, rate_dps, last = _FOUR_FLOAT_TYPES[kind], v[0], v[1], v[2], v[3]
        if kind == T_VELOCITY_WORLD or kind == T_LEGACY_VELOCITY:
            a, b, rate_dps, last = v[0], v[1], v[3], v[2]  # vx, vy, yaw rate, vz
        if kind in (T_LEGACY_VELOCITY, T_LEGACY_ZDISTANCE, T_LEGACY_HOVER):
            rate_dps = -rate_dps  # legacy yaw rates are inverted
        if self._dropped():
            return
        self.note(name, tuple(float(x) for x in v))
        rate = math.radians(rate_dps)
        if name == fc.VELOCITY_WORLD:
            sp = fc.velocity_world(board.vec_to_board(np.array([a, b, last])), rate)
        elif name == fc.HOVER:
            sp = fc.hover(a, b, rate, last)
        elif name == fc.ZDISTANCE:
            sp = fc.zdistance(a, b, rate, last)
        else:
            sp = fc.althold(a, b, rate, last)
        # positions the decoder leaves at zero are zero in the world frame
        sp.pos = board.pos_to_board(np.array([0.0, 0.0, sp.pos[2]]))
        vehicle.setpoint(sp)

    # ----- supervisor -----
    def supervisor(self, ch: int, data: bytes) -> None:
        """One packet on the supervisor port."""
        if not data:
            return
        cmd = data[0]
        with self.srv._lock:
            if ch == 0:
                bits = self.srv.vehicle.supervisor_info()
                if cmd == SUP_GET_STATE_BITFIELD:
                    self._sup_reply(cmd, struct.pack("<H", bits))
                elif 0x01 <= cmd <= 0x0B:
                    self._sup_reply(cmd, bytes([(bits >> (cmd - 1)) & 1]))
            elif ch == 1:
                if cmd == SUP_ARM and len(data) >= 2:
                    self.arm(bool(data[1]))
                elif cmd == SUP_RECOVER:
                    self.recover()
                elif cmd == SUP_EMERGENCY_STOP:
                    self.emergency_stop()
                    self._sup_reply(cmd, b"", ch=1)
                elif cmd == SUP_EMERGENCY_STOP_WATCHDOG:
                    self.emergency_stop_watchdog()
                    self._sup_reply(cmd, b"", ch=1)
                else:
                    self.note("unsupported", (codec.PORT_SUPERVISOR, ch, cmd))

    def _sup_reply(self, cmd: int, body: bytes, ch: int = 0) -> None:
        self.srv.send(codec.PORT_SUPERVISOR, ch, bytes([0x80 | cmd]) + body)

    def arm(self, do_arm: bool) -> None:
        """An arming request (supervisor port, or the platform port of protocol < 12)."""
        vehicle = self.srv.vehicle
        self.note("arm", (do_arm,))
        ok = bool(vehicle.arm(do_arm))
        armed = bool(vehicle.supervisor_info() & IS_ARMED)
        self._sup_reply(SUP_ARM, bytes([ok, armed]), ch=1)

    def recover(self) -> None:
        """A crash-recovery request."""
        ok = bool(self.srv.vehicle.crash_recovery())
        self.note("crash_recovery", (ok,))
        self._sup_reply(SUP_RECOVER, bytes([1, ok]), ch=1)

    def emergency_stop(self) -> None:
        """Emergency stop: motors off, the drone locked."""
        self.note("emergency_stop", ())
        self.srv.vehicle.emergency_stop()

    def emergency_stop_watchdog(self) -> None:
        """Refresh the emergency-stop watchdog."""
        self.srv.vehicle.emergency_stop_watchdog()
