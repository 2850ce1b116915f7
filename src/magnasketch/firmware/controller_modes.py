"""How the controllers read a setpoint's modes (``controller_pid.c``, ``controller_mellinger.c``),
once per 10 ms frame, for every setpoint kind of :mod:`magnasketch.firmware.commander`.

PID (``controllerPid``):

- yaw: velocity mode integrates the desired yaw with the yaw rate (deg/s, the firmware at 500 Hz,
  here the same total per 10 ms frame; ``yawMaxDelta`` is 0 by default: no limit), absolute mode
  takes the setpoint's yaw, else the quaternion's; wrapped to [-180, 180] deg; with
  ``pid_attitude.yawMaxDelta`` set, a yaw-rate setpoint's desired yaw stays within it of the
  current yaw. A non-finite yaw
  keeps the previous desired yaw (deviation: the firmware's ``capAngle`` loops would not end);
- the position controller runs for x, y, z with their modes: absolute axes through the position
  PIDs, velocity axes take the setpoint velocity (world frame, rotated into the yaw-aligned body
  frame, or already body-frame with ``velocity_body``), then the velocity PIDs give roll, pitch and
  thrust (:class:`magnasketch.firmware.pid.PositionController`);
- if x or y is off, roll and pitch are the setpoint's attitude (deg; level-out: 0);
- if z is off (RPYT, manual, CPPM), the thrust is the setpoint's (PWM; 0: motors off, and the
  firmware resets the PIDs);
- roll / pitch in velocity mode (rate mode of RPYT, manual, CPPM): the rate loop's desired rate
  is the setpoint's attitude rate (deg/s, legacy pitch) instead of the attitude PID's output.

Mellinger (``controllerMellinger``): x/y absolute -> full position/velocity/acceleration control
with the setpoint's yaw (velocity mode: the current yaw plus rate x 2 ms); else roll and pitch
absolute with z off -> "manual mode, no assist": the desired rotation is the setpoint's roll,
pitch and yaw; any other combination -> "hover using the received z setpoint": no x/y force,
current yaw, z from the setpoint's z position and velocity (its acceleration unused). With z off
the thrust is the setpoint's. The attitude rates feed the rate error. A non-finite yaw becomes
the current one. Board frame, SI units except where noted.
"""

from __future__ import annotations

import math

import numpy as np

from magnasketch.firmware.commander import ABS, OFF, VEL, Setpoint
from magnasketch.firmware.pid import RATE_PITCH, RATE_ROLL, PositionController
from magnasketch.model.attitude import yaw_xyzw

MELLINGER_DT_S = 0.002
MEL_HOVER, MEL_XY_ABS, MEL_MANUAL = 0, 1, 2
"""The Mellinger branches (``mellinger_step``'s ``mode``)."""
N_MEL_SP = 17
"""Mellinger setpoint vector: pos, vel, acc, yaw rad, attitude rates rad/s (13), roll deg,
legacy pitch deg, thrust PWM, z off (1.0 / 0.0)."""


def _cap_deg(a: float) -> float:
    """``capAngle``: an angle in [-180, 180] deg (its loops, in one step: a huge value would
    keep them, and the simulator, busy for ever)."""
    return math.remainder(a, 360.0)


def pid_inputs(
    poscon: PositionController,
    sp: Setpoint,
    pos: np.ndarray,
    vel: np.ndarray,
    yaw_rad: float,
    yaw_des_deg: float,
    dt_s: float,
    yaw_max_delta_deg: float = 0.0,
) -> tuple[float, float, float, float, int, float, float]:
    """One frame of the PID controller's outer part: (thrust PWM, roll deg, legacy pitch deg,
    desired yaw deg, rate-mode bits, roll rate deg/s, legacy pitch rate deg/s) for the attitude
    and rate loops. ``yaw_des_deg`` is the previous desired yaw (kept by the caller),
    ``pos``/``vel``/``yaw_rad`` the state estimate, ``dt_s`` the frame (0.01 s),
    ``yaw_max_delta_deg`` ``pid_attitude.yawMaxDelta`` (0: no limit)."""
    x, y, z, roll_mode, pitch_mode, yaw_mode, quat_mode = sp.modes
    new = yaw_des_deg
    if yaw_mode == VEL:
        new = yaw_des_deg + math.degrees(sp.rates[2]) * dt_s
        if yaw_max_delta_deg != 0.0 and math.isfinite(new):  # keep it near the current yaw
            yaw_deg = math.degrees(yaw_rad)
            delta = _cap_deg(new - yaw_deg)
            if abs(delta) > yaw_max_delta_deg:
                new = yaw_deg + math.copysign(yaw_max_delta_deg, delta)
    elif yaw_mode == ABS:
        new = math.degrees(sp.yaw)
    elif quat_mode == ABS:
        new = math.degrees(yaw_xyzw(sp.quat))
    if math.isfinite(new):  # a NaN / inf yaw is ignored (the firmware's capAngle would hang)
        yaw_des_deg = _cap_deg(new)
    thrust, roll, pitch = poscon.update(
        (sp.pos[0], sp.pos[1], sp.pos[2]), (x == ABS, y == ABS, z == ABS),
        (sp.vel[0], sp.vel[1], sp.vel[2]), pos, vel, yaw_rad, sp.velocity_body,
    )  # fmt: skip
    if z == OFF:  # manual thrust
        thrust = sp.thrust
    if x == OFF or y == OFF:  # the setpoint's attitude (level-out: level)
        roll, pitch = sp.attitude_deg
    rate_mode = (RATE_ROLL if roll_mode == VEL else 0) | (RATE_PITCH if pitch_mode == VEL else 0)
    return (thrust, roll, pitch, yaw_des_deg, rate_mode, math.degrees(sp.rates[0]),
            math.degrees(sp.rates[1]))  # fmt: skip


def mellinger_inputs(sp: Setpoint, yaw_rad: float) -> tuple[np.ndarray, int]:
    """The Mellinger controller's setpoint vector (:data:`N_MEL_SP`) and its branch
    (``MEL_XY_ABS``, ``MEL_MANUAL``, ``MEL_HOVER``), from a setpoint and the current yaw (rad)."""
    x, _y, z, roll_mode, pitch_mode, yaw_mode, quat_mode = sp.modes
    xy_abs = x == ABS
    if xy_abs:
        branch = MEL_XY_ABS
    elif roll_mode == ABS and pitch_mode == ABS and z == OFF:
        branch = MEL_MANUAL
    else:
        branch = MEL_HOVER
    if yaw_mode == VEL:
        yaw = yaw_rad + float(sp.rates[2]) * MELLINGER_DT_S
    elif yaw_mode == ABS:
        yaw = sp.yaw
    elif quat_mode == ABS:
        yaw = yaw_xyzw(sp.quat)
    else:
        yaw = 0.0
    if not math.isfinite(yaw):
        yaw = yaw_rad
    out = np.zeros(N_MEL_SP)
    out[0:3] = sp.pos
    out[3:6] = sp.vel
    out[6:9] = sp.acc if xy_abs else 0.0
    out[9] = yaw
    out[10:13] = sp.rates
    out[13], out[14] = sp.attitude_deg
    out[15] = sp.thrust
    out[16] = 1.0 if z == OFF else 0.0
    return out, branch
