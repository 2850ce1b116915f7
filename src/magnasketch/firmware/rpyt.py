"""Attitude-and-thrust setpoints: the legacy RPYT commander (CRTP port 3,
``crtp_commander_rpyt.c``) and the generic commander's manual (type 11) and CPPM-emulation (type
3) setpoints (``crtp_commander_generic.c``), decoded into :class:`Setpoint` s as the firmware
2026.08 decodes them. Facts carried over: names, modes, constants, defaults; not the code.

RPYT ``<fffH`` (roll deg, pitch deg as sent: cflib's ``send_setpoint`` negates it, yaw, thrust
0-65535), read with the ``flightmode.*`` parameters:

- thrust lock: locked at boot (whenever the commander's priority is "disabled", i.e. before the
  first setpoint) until a packet with thrust 0 arrives; locked or below ``MIN_THRUST`` (1000):
  thrust 0, else ``min(thrust, MAX_THRUST)`` (60000). z is off: the controller passes the thrust
  through. ``flightmode.althold``: z velocity ``(thrust - 32767) / 32767`` m/s instead, thrust 0;
- ``flightmode.stabModeRoll`` / ``stabModePitch`` (0 rate, 1 angle: the default): angle mode
  sets the attitude (deg), rate mode the attitude rate (deg/s) and angle 0; x/y off;
- ``flightmode.poshold``: x/y velocity (world) ``pitch / 30``, ``roll / 30`` m/s, roll/pitch off;
- ``flightmode.posSet`` (and thrust != 0): absolute position ``(-pitch, roll, thrust / 1000)`` m,
  absolute yaw ``yaw`` deg, thrust 0;
- yaw (unless posSet): ``flightmode.stabModeYaw`` 0 (rate, the default): yaw rate ``-yaw`` deg/s
  (the legacy rate is inverted) and ``flightmode.yawMode`` applied to roll/pitch (2 x-mode: as is,
  1 plus-mode: rotated by 45 deg, 0 carefree: the firmware asserts, see :func:`rpyt`'s None);
  1 (angle): absolute yaw ``yaw`` deg.

Manual ``<fffHB`` (roll, pitch deg or deg/s, yaw rate deg/s, thrust, rate flag): roll/pitch
angle or rate, yaw rate as sent (not inverted), thrust as sent, x/y/z off. CPPM ``<B4H...``
(number of aux channels, roll, pitch, yaw, thrust channels 1000-2000 us, aux): self-levelling
(angles up to 50 deg) unless aux channel 0 is below 1500 (rates up to 720 deg/s), yaw rate up to
400 deg/s, thrust ``(ch - 1000) / 1000 * 65535`` (>= 0), roll/pitch/yaw inverted; the scales are
the firmware's defaults (its ``cppm.*`` parameters are not in the TOC here).

Frames: everything as the firmware's setpoint holds it (world frame positions and velocities, the
legacy pitch sign); the CRTP handler maps positions, velocities and absolute yaws to the board.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable

import numpy as np

from magnasketch.firmware.commander import (
    ABS,
    CPPM,
    MANUAL,
    OFF,
    PRIO_DISABLE,
    RPYT,
    VEL,
    Setpoint,
)

MIN_THRUST, MAX_THRUST = 1000.0, 60000.0
RATE, ANGLE = 0, 1
CAREFREE, PLUSMODE, XMODE = 0, 1, 2
CPPM_ROLL_RATE_DPS = CPPM_PITCH_RATE_DPS = 720.0
CPPM_ROLL_ANGLE_DEG = CPPM_PITCH_ANGLE_DEG = 50.0
CPPM_YAW_RATE_DPS = 400.0
MAX_AUX_RC_CHANNELS = 10
UINT16_MAX = 65535.0


class RpytDecoder:
    """The RPYT decoder's state: the thrust lock (``thrustLocked``, locked at boot)."""

    def __init__(self) -> None:
        self.thrust_locked = True

    def decode(
        self,
        values: tuple[float, float, float, int],
        param: Callable[[str], float],
        priority: int,
    ) -> Setpoint | None:
        """The setpoint of an RPYT packet ``(roll, pitch, yaw, thrust)``; ``param(name)`` reads
        a ``flightmode.*`` parameter, ``priority`` is the commander's active priority. None
        where the firmware asserts (carefree yaw mode with yaw in rate mode)."""
        roll, pitch, yaw, raw = (float(values[0]), float(values[1]), float(values[2]),
                                 int(values[3]))  # fmt: skip
        if priority == PRIO_DISABLE:
            self.thrust_locked = True
        if raw == 0:
            self.thrust_locked = False
        thrust = 0.0 if self.thrust_locked or raw < MIN_THRUST else min(float(raw), MAX_THRUST)
        pos, vel, rates = np.zeros(3), np.zeros(3), np.zeros(3)
        att = [0.0, 0.0]
        yaw_abs = 0.0
        z = OFF
        if param("flightmode.althold"):
            thrust, z = 0.0, VEL
            vel[2] = (raw - 32767.0) / 32767.0
        pos_set_mode = bool(param("flightmode.posSet"))
        pos_set = pos_set_mode and raw != 0
        if param("flightmode.poshold"):
            x = y = VEL
            r_mode = p_mode = OFF
            vel[0], vel[1] = pitch / 30.0, roll / 30.0
        elif pos_set:
            x = y = z = ABS
            r_mode = p_mode = OFF
            pos[:] = (-pitch, roll, raw / 1000.0)
            thrust = 0.0
        else:
            x = y = OFF
            r_mode = ABS if param("flightmode.stabModeRoll") == ANGLE else VEL
            p_mode = ABS if param("flightmode.stabModePitch") == ANGLE else VEL
            if r_mode == VEL:
                rates[0] = math.radians(roll)
            else:
                att[0] = roll
            if p_mode == VEL:
                rates[1] = math.radians(pitch)
            else:
                att[1] = pitch
        if pos_set_mode:  # the firmware leaves the yaw as posSet set it
            y_mode = ABS
            yaw_abs = yaw
        elif param("flightmode.stabModeYaw") == RATE:
            y_mode = VEL
            rates[2] = math.radians(-yaw)  # the legacy rate input is inverted
            mode = int(param("flightmode.yawMode"))
            if mode == CAREFREE:
                return None
            if mode == PLUSMODE:
                att = _rotated(att, math.radians(45.0))
        else:
            y_mode = ABS
            yaw_abs = yaw
        return Setpoint(RPYT, pos, vel, yaw=math.radians(yaw_abs), rates=rates,
                        attitude_deg=(att[0], att[1]), modes=(x, y, z, r_mode, p_mode, y_mode, OFF),
                        thrust=thrust)  # fmt: skip


def _rotated(att: list[float], yaw_rad: float) -> list[float]:
    """``rotateYaw``: roll/pitch angles turned by ``yaw_rad`` (what is "front" changes)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return [att[0] * c - att[1] * s, att[1] * c + att[0] * s]


MANUAL_FMT = "<fffHB"
MANUAL_BYTES = struct.calcsize(MANUAL_FMT)


def manual(body: bytes) -> Setpoint:
    """``manualDecoder``: a manual setpoint (``MANUAL_BYTES`` bytes, checked by the caller)."""
    roll, pitch, yawrate, thrust, rate = struct.unpack(MANUAL_FMT, body)
    rates = np.array([0.0, 0.0, math.radians(yawrate)])
    att = (0.0, 0.0)
    if rate == 1:  # the firmware compares the char with true
        rates[0], rates[1] = math.radians(roll), math.radians(pitch)
        rp = VEL
    else:
        att = (roll, pitch)
        rp = ABS
    return Setpoint(MANUAL, rates=rates, attitude_deg=att, modes=(OFF, OFF, OFF, rp, rp, VEL, OFF),
                    thrust=float(thrust))  # fmt: skip


def cppm_size(body: bytes) -> int:
    """The size a CPPM packet must have: 9 bytes and 2 per aux channel of its header."""
    return 9 + 2 * (body[0] & 0x0F) if body else 9


def cppm(body: bytes) -> Setpoint:
    """``cppmEmuDecoder``: an emulated RC (``cppm_size(body)`` bytes, checked by the caller)."""
    n_aux = body[0] & 0x0F
    ch = struct.unpack(f"<{4 + n_aux}H", body[1 : 9 + 2 * n_aux])
    roll_c, pitch_c, yaw_c, thrust_c = ch[:4]
    level = not (n_aux >= 1 and ch[4] < 1500)

    def unit(v: int, mid: float, rng: float) -> float:
        return (v - mid) / rng

    rates = np.zeros(3)
    att = (0.0, 0.0)
    if level:
        att = (-unit(roll_c, 1500, 500) * CPPM_ROLL_ANGLE_DEG,
               -unit(pitch_c, 1500, 500) * CPPM_PITCH_ANGLE_DEG)  # fmt: skip
    else:
        rates[0] = math.radians(-unit(roll_c, 1500, 500) * CPPM_ROLL_RATE_DPS)
        rates[1] = math.radians(-unit(pitch_c, 1500, 500) * CPPM_PITCH_RATE_DPS)
    rates[2] = math.radians(-unit(yaw_c, 1500, 500) * CPPM_YAW_RATE_DPS)
    thrust = max(unit(thrust_c, 1000, 1000) * UINT16_MAX, 0.0)
    rp = ABS if level else VEL
    return Setpoint(CPPM, rates=rates, attitude_deg=att, modes=(OFF, OFF, OFF, rp, rp, VEL, OFF),
                    thrust=thrust)  # fmt: skip
