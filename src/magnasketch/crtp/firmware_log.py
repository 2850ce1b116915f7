"""The values of the virtual Crazyflie's log variables, world (positioning) frame.

Each log group has a function computing its variables from one instant of the vehicle (the
:class:`~magnasketch.firmware.interface.Vehicle` calls, plus, where the vehicle has them, the
simulator's setpoint, controller and motor state: the kinematic stand-in of the tests has none and
reads 0 there). Only the groups a due log block asks for are computed.

Modelled: the estimate (``stateEstimate``, ``stateEstimateZ``, ``kalman`` states, position and
velocity variances of the covariance model in :mod:`magnasketch.sim.sensors`), the setpoint
(``ctrltarget``, ``ctrltargetZ``), the controllers' outputs (``controller``, ``ctrlMel``: thrust
and roll/pitch/yaw commands recovered exactly from the four motor commands by inverting the power
distribution, unless a motor saturated; desired attitude and thrust of the PID; ``posCtl`` from the
position PIDs; ``pid_attitude`` / ``pid_rate`` terms from the attitude and rate PIDs), motors,
``stabilizer``, gyro (true body rates), accelerometer (specific force of the thrust, no drag),
barometer (standard atmosphere at the height), battery (``pm``: voltage, level from the firmware's
LiPo curve, state ``lowPower`` below ``pm.lowVoltage`` at once, without the firmware's 5 s delay),
supervisor bits, Lighthouse status, and ``sim.*`` (ground truth). Fixed plausible values:
:data:`FIXED` (loop rates, Kalman attitude variances, radio link); everything else reads 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from magnasketch.crtp.codec import compress_quat
from magnasketch.firmware import pid as P
from magnasketch.firmware import supervisor as SV
from magnasketch.firmware.stabilizer import (
    C_PITCH,
    C_RATE_MODE,
    C_RATE_PITCH,
    C_RATE_ROLL,
    C_ROLL,
    C_THRUST,
    C_YAW,
)
from magnasketch.model.attitude import euler_deg_xyzw
from magnasketch.model.params import GRAV, KT, MASS

if TYPE_CHECKING:
    from magnasketch.board import BoardPose
    from magnasketch.firmware.interface import Vehicle

LIPO_CURVE_V = (3.00, 3.78, 3.83, 3.87, 3.89, 3.92, 3.96, 4.00, 4.04, 4.10)
"""The firmware's typical LiPo charge curve: voltage at 0 %, 10 %, ... 90 % (``pm_stm32f4.c``)."""
PM_BATTERY, PM_LOW_POWER = 0, 3
"""``pm.state`` values (``PMStates``): on battery, low power."""
MODE_DISABLE, MODE_ABS, MODE_VELOCITY = 0, 1, 2
"""``stab_mode_t`` values of ``ctrltarget.mode_*``."""
STAB_MODE = {"off": MODE_DISABLE, "abs": MODE_ABS, "vel": MODE_VELOCITY}
"""A setpoint's mode (:mod:`magnasketch.firmware.commander`) -> its ``stab_mode_t`` value."""
FIXED: dict[str, float] = {
    "stabilizer.rtStab": 1000.0,  # the stabilizer loop, 1 kHz
    "kalman.rtPred": 100.0, "kalman.rtFinal": 100.0, "kalman.rtUpdate": 100.0,  # PREDICT_RATE
    "kalman.varD0": 1e-4, "kalman.varD1": 1e-4, "kalman.varD2": 1e-4,  # initial attitude SD 0.01
    "sensfusion6.qw": 1.0,
    "radio.rssi": 35.0, "radio.isConnected": 1.0,
    "baro.temp": 25.0,
}  # fmt: skip
"""Fixed plausible values of variables the simulator does not model."""


class Instant:
    """One instant of the vehicle, each quantity computed once when first asked for."""

    def __init__(self, vehicle: Vehicle, board: BoardPose, airborne: bool) -> None:
        self.v, self.board, self.airborne = vehicle, board, airborne

    @cached_property
    def est(self) -> dict[str, float]:
        return self.v.estimate()

    @cached_property
    def pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Estimated position, velocity and quaternion (xyzw), world frame."""
        e = self.est
        pos_b = np.array([e["stateEstimate.x"], e["stateEstimate.y"], e["stateEstimate.z"]])
        vel_b = np.array([e.get(f"stateEstimate.v{a}", 0.0) for a in "xyz"])
        q_b = np.array([e.get(f"stateEstimate.q{a}", 1.0 if a == "w" else 0.0) for a in "xyzw"])
        b = self.board
        return b.pos_to_world(pos_b), b.vec_to_world(vel_b, at_board=pos_b), b.quat_to_world(q_b)

    @cached_property
    def euler(self) -> tuple[float, float, float]:
        """Estimated roll, legacy pitch (the firmware's sign: nose down positive), yaw (deg)."""
        roll, pitch, yaw = euler_deg_xyzw(self.pose[2])
        return roll, -pitch, yaw

    @cached_property
    def x(self) -> np.ndarray:
        return np.asarray(self.v.true_state(), float)

    @cached_property
    def gyro_dps(self) -> np.ndarray:
        """True body rates (deg/s)."""
        return np.degrees(self.x[10:13])

    @cached_property
    def acc_g(self) -> np.ndarray:
        """Specific force in the body frame (g): the thrust in flight, the floor's support on it."""
        w, qx, qy, qz = self.x[3:7]
        up_body = np.array([2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx),
                            1 - 2 * (qx * qx + qy * qy)])  # fmt: skip
        plant, u = getattr(self.v, "plant", None), getattr(self.v, "u", None)
        if plant is None or u is None:
            return up_body
        thrust_g = float(plant[KT] * np.sum(u) / (plant[MASS] * plant[GRAV]))
        return up_body if not self.airborne and thrust_g < 1.0 else np.array([0.0, 0.0, thrust_g])

    @cached_property
    def pwm(self) -> np.ndarray:
        return np.asarray(self.v.motors(), float) * 65535.0

    @cached_property
    def actuator(self) -> tuple[float, float, float, float]:
        """(thrust, roll, legacy pitch, yaw) the power distribution turned into the motor PWM."""
        m1, m2, m3, m4 = self.pwm
        return ((m1 + m2 + m3 + m4) / 4, (m3 + m4 - m1 - m2) / 2, (m1 + m4 - m2 - m3) / 2,
                (m1 + m3 - m2 - m4) / 4)  # fmt: skip

    @cached_property
    def setpoint(self) -> Any:
        sp = getattr(self.v, "sp", None)
        return None if sp is None or sp.is_null else sp

    def param(self, name: str, default: float = 0.0) -> float:
        try:
            return float(self.v.get_param(name))
        except KeyError:
            return default


def _state_estimate(i: Instant) -> dict[str, float]:
    pos, vel, q = i.pose
    acc_w = _world_acc_g(i)
    out = {f"stateEstimate.{a}": float(v) for a, v in zip("xyz", pos, strict=True)}
    out |= {f"stateEstimate.v{a}": float(v) for a, v in zip("xyz", vel, strict=True)}
    out |= {f"stateEstimate.a{a}": float(v) for a, v in zip("xyz", acc_w, strict=True)}
    out |= {f"stateEstimate.q{a}": float(v) for a, v in zip("xyzw", q, strict=True)}
    out |= dict(zip(("stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw"), i.euler,
                    strict=True))  # fmt: skip
    return out


def _world_acc_g(i: Instant) -> np.ndarray:
    """Acceleration without gravity, world frame (g), from the specific force."""
    x, y, z, w = i.pose[2]
    f = i.acc_g
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])  # fmt: skip
    return rot @ f - np.array([0.0, 0.0, 1.0])


def _state_estimate_z(i: Instant) -> dict[str, float]:
    pos, vel, q = i.pose
    acc = _world_acc_g(i) * 9.81
    out = {f"stateEstimateZ.{a}": 1000.0 * float(v) for a, v in zip("xyz", pos, strict=True)}
    out |= {f"stateEstimateZ.v{a}": 1000.0 * float(v) for a, v in zip("xyz", vel, strict=True)}
    out |= {f"stateEstimateZ.a{a}": 1000.0 * float(v) for a, v in zip("xyz", acc, strict=True)}
    r = np.radians(i.gyro_dps) * 1000.0
    out |= {"stateEstimateZ.quat": float(compress_quat(q)), "stateEstimateZ.rateRoll": r[0],
            "stateEstimateZ.ratePitch": -r[1], "stateEstimateZ.rateYaw": r[2]}  # fmt: skip
    return out


def _kalman(i: Instant) -> dict[str, float]:
    e = i.est
    pos, vel, q = i.pose
    x, y, z, w = q
    body_vel = np.array([  # R' v: the filter's velocity states are in the body frame
        (1 - 2 * (y * y + z * z)) * vel[0] + 2 * (x * y + z * w) * vel[1] + 2 * (x * z - y * w) * vel[2],
        2 * (x * y - z * w) * vel[0] + (1 - 2 * (x * x + z * z)) * vel[1] + 2 * (y * z + x * w) * vel[2],
        2 * (x * z + y * w) * vel[0] + 2 * (y * z - x * w) * vel[1] + (1 - 2 * (x * x + y * y)) * vel[2],
    ])  # fmt: skip
    out = {f"kalman.state{a}": float(v) for a, v in zip("XYZ", pos, strict=True)}
    out |= {f"kalman.stateP{a}": float(v) for a, v in zip("XYZ", body_vel, strict=True)}
    for a in "XYZ":
        out[f"kalman.varP{a}"] = e.get(f"kalman.varP{a}", 0.0)
        out[f"kalman.var{a}"] = e.get(f"kalman.var{a}", out[f"kalman.varP{a}"])
    out |= {"kalman.q0": w, "kalman.q1": x, "kalman.q2": y, "kalman.q3": z}
    return out


def _stabilizer(i: Instant) -> dict[str, float]:
    roll, pitch, yaw = i.euler
    return {"stabilizer.roll": roll, "stabilizer.pitch": pitch, "stabilizer.yaw": yaw,
            "stabilizer.thrust": i.actuator[0]}  # fmt: skip


def _ctrltarget(i: Instant, group: str = "ctrltarget", scale: float = 1.0) -> dict[str, float]:
    sp = i.setpoint
    if sp is None:
        return {}
    b = i.board
    vel = sp.vel if sp.velocity_body else b.vec_to_world(sp.vel, at_board=sp.pos)  # hover: body
    vals = {"": b.pos_to_world(sp.pos), "v": vel,
            "a": b.vec_to_world(sp.acc, at_board=sp.pos)}  # fmt: skip
    out = {f"{group}.{k}{a}": scale * float(c) for k, vec in vals.items()
           for a, c in zip("xyz", vec, strict=True)}  # fmt: skip
    if group == "ctrltarget":
        names = ("x", "y", "z", "roll", "pitch", "yaw", "quat")
        out |= {f"ctrltarget.mode_{n}": float(STAB_MODE[m])
                for n, m in zip(names, sp.modes, strict=True)}  # fmt: skip
        # attitude (deg, legacy pitch), the yaw *rate* setpoint as "yaw" (deg/s), thrust (PWM)
        out |= {"ctrltarget.roll": sp.attitude_deg[0], "ctrltarget.pitch": sp.attitude_deg[1],
                "ctrltarget.yaw": math.degrees(float(sp.rates[2])),
                "ctrltarget.thrust": sp.thrust}  # fmt: skip
    return out


def _controller(i: Instant, group: str) -> dict[str, float]:
    """``controller.*`` (PID) or ``ctrlMel.*``: the group of the controller that runs."""
    mel = getattr(i.v, "controller", "pid") == "mellinger"
    if mel != (group == "ctrlMel") or not i.pwm.any():
        return {}
    thrust, roll, pitch, yaw = i.actuator
    g = np.radians(i.gyro_dps)
    out = {f"{group}.cmd_thrust": thrust, f"{group}.cmd_roll": roll, f"{group}.cmd_pitch": pitch,
           f"{group}.cmd_yaw": yaw, f"{group}.r_roll": g[0], f"{group}.r_pitch": -g[1],
           f"{group}.r_yaw": g[2], f"{group}.accelz": float(i.acc_g[2])}  # fmt: skip
    cmd = getattr(i.v, "cmd", None)
    if not mel and cmd is not None:
        out |= {"controller.actuatorThrust": float(cmd[C_THRUST]),
                "controller.roll": float(cmd[C_ROLL]), "controller.pitch": float(cmd[C_PITCH]),
                "controller.yaw": float(cmd[C_YAW]) + math.degrees(i.board.yaw_rad)}  # fmt: skip
    state = getattr(i.v, "mel_state", None)
    if mel and state is not None:
        ie = i.board.vec_to_world(np.asarray(state[0:3], float))
        out |= {f"ctrlMel.i_err_{a}": float(v) for a, v in zip("xyz", ie, strict=True)}
    return out


def _pos_ctl(i: Instant) -> dict[str, float]:
    pid = getattr(i.v, "poscon", None)
    if pid is None or getattr(i.v, "controller", "pid") != "pid":
        return {}
    pos, vel, _ = i.pose
    c, s = math.cos(math.radians(i.euler[2])), math.sin(math.radians(i.euler[2]))
    out = {"posCtl.bodyX": pos[0] * c + pos[1] * s, "posCtl.bodyY": -pos[0] * s + pos[1] * c,
           "posCtl.bodyVX": vel[0] * c + vel[1] * s, "posCtl.bodyVY": -vel[0] * s + vel[1] * c}  # fmt: skip
    out["posCtl.targetX"] = out["posCtl.bodyX"] + pid.px.error
    out["posCtl.targetY"] = out["posCtl.bodyY"] + pid.py.error
    out["posCtl.targetZ"] = pid.pz.desired + pos[2] - i.est["stateEstimate.z"]  # board -> world
    for n, p in (("X", pid.px), ("Y", pid.py), ("Z", pid.pz), ("VX", pid.vx), ("VY", pid.vy),
                 ("VZ", pid.vz)):  # fmt: skip
        out |= {f"posCtl.{n}p": p.kp * p.error, f"posCtl.{n}i": p.ki * p.integ,
                f"posCtl.{n}ff": p.kff * p.desired}  # fmt: skip
        if n.startswith("V"):
            out[f"posCtl.target{n}"] = p.desired
    return out


def _pid_terms(i: Instant) -> dict[str, float]:
    """``pid_attitude.*_out*`` (deg/s) and ``pid_rate.*_out*`` (PWM): the P, I, D and FF terms of
    the six attitude / rate PIDs at this instant, from their gains, integrals and the estimate
    (D: the attitude loop's is ``-kd`` times the measured rate; the rate loop's reads 0)."""
    g, s, cmd = (getattr(i.v, n, None) for n in ("att_gains", "att_state", "cmd"))
    if g is None or s is None or cmd is None or getattr(i.v, "controller", "pid") != "pid":
        return {}
    if not i.pwm.any():
        return {}
    roll, pitch, yaw = i.euler
    yaw_b = yaw - math.degrees(i.board.yaw_rad)
    desired = (float(cmd[C_ROLL]), float(cmd[C_PITCH]), float(cmd[C_YAW]))
    measured = (roll, pitch, yaw_b)
    rates = (float(i.gyro_dps[0]), -float(i.gyro_dps[1]), float(i.gyro_dps[2]))
    out: dict[str, float] = {}
    rate_des = []
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        b = k * P.N_PID_GAINS
        err = desired[k] - measured[k]
        if axis == "yaw":
            err = math.remainder(err, 360.0)
        terms = (g[b + P.K_P] * err, g[b + P.K_I] * s[P.S_INTEG + k],
                 -g[b + P.K_D] * rates[k], g[b + P.K_FF] * desired[k])  # fmt: skip
        out |= {f"pid_attitude.{axis}_out{n}": float(v)
                for n, v in zip(("P", "I", "D", "FF"), terms, strict=True)}  # fmt: skip
        rate_des.append(sum(terms))
    mode = int(cmd[C_RATE_MODE])
    if mode & P.RATE_ROLL:
        rate_des[0] = float(cmd[C_RATE_ROLL])
    if mode & P.RATE_PITCH:
        rate_des[1] = float(cmd[C_RATE_PITCH])
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        b = (k + 3) * P.N_PID_GAINS
        terms = (g[b + P.K_P] * (rate_des[k] - rates[k]), g[b + P.K_I] * s[P.S_INTEG + 3 + k], 0.0,
                 g[b + P.K_FF] * rate_des[k])  # fmt: skip
        out |= {f"pid_rate.{axis}_out{n}": float(v)
                for n, v in zip(("P", "I", "D", "FF"), terms, strict=True)}  # fmt: skip
    return out


def _sensors(i: Instant) -> dict[str, float]:
    g, a = i.gyro_dps, i.acc_g
    asl = float(i.board.pos_to_world(i.x[0:3])[2])
    out = {f"gyro.{n}": float(v) for n, v in zip("xyz", g, strict=True)}
    out |= {f"acc.{n}": float(v) for n, v in zip("xyz", a, strict=True)}
    return out | {"baro.asl": asl, "baro.pressure": 1013.25 * (1 - 2.25577e-5 * asl) ** 5.25588}


def _pm(i: Instant) -> dict[str, float]:
    vbat = i.est.get("pm.vbat", math.nan)
    level = 0 if not vbat >= LIPO_CURVE_V[0] else sum(vbat > v for v in LIPO_CURVE_V[:9])
    low = vbat < i.param("pm.lowVoltage", 3.2)
    return {"pm.vbat": vbat, "pm.vbatMV": 1000.0 * vbat, "pm.batteryLevel": 10.0 * level,
            "pm.state": float(PM_LOW_POWER if low else PM_BATTERY)}  # fmt: skip


def _supervisor(i: Instant) -> dict[str, float]:
    bits = int(i.v.supervisor_info())
    return {"supervisor.info": float(bits), "supervisor.accNorm": float(np.linalg.norm(i.acc_g)),
            "sys.canfly": float(bool(bits & SV.CAN_FLY)),
            "sys.isFlying": float(bool(bits & SV.IS_FLYING)),
            "sys.isTumbled": float(bool(bits & SV.IS_TUMBLED))}  # fmt: skip


def _lighthouse(i: Instant) -> dict[str, float]:
    e = i.est
    active = e.get("lighthouse.bsActive", 0b11)
    avail = i.param("lighthouse.bsAvailable", 0b11)
    out = {"lighthouse.status": e.get("lighthouse.status", 2.0), "lighthouse.bsActive": active,
           "lighthouse.bsReceive": active, "lighthouse.bsAvailable": avail,
           "lighthouse.bsGeoVal": avail, "lighthouse.bsCalVal": avail,
           "lighthouse.bsCalCon": avail, "lighthouse.bsCalUd": active}  # fmt: skip
    if i.param("lighthouse.method", 1.0) == 0:  # crossing beams: a position of its own
        out |= {f"lighthouse.{a}": float(v) for a, v in zip("xyz", i.pose[0], strict=True)}
    return out


def _truth(i: Instant) -> dict[str, float]:
    """The ``sim.*`` values, world frame: stylus tip, normal force, inking, true pose."""
    c = i.v.contact()
    b = i.board
    tip = b.pos_to_world(np.asarray(c["tip"], float))
    pos = b.pos_to_world(i.x[0:3])
    qw = b.quat_to_world(np.array([i.x[4], i.x[5], i.x[6], i.x[3]]))
    out = {f"sim.tip{a}": float(v) for a, v in zip("XYZ", tip, strict=True)}
    out |= {f"sim.true{a}": float(v) for a, v in zip("XYZ", pos, strict=True)}
    out |= {"sim.trueQw": qw[3], "sim.trueQx": qw[0], "sim.trueQy": qw[1], "sim.trueQz": qw[2]}
    out |= {"sim.normalF": float(c["normal_force_N"]), "sim.ink": float(bool(c["inking"])),
            "sim.airborne": float(i.airborne)}  # fmt: skip
    return out


GROUPS: dict[str, Callable[[Instant], dict[str, float]]] = {
    "stateEstimate": _state_estimate,
    "stateEstimateZ": _state_estimate_z,
    "kalman": _kalman,
    "stabilizer": _stabilizer,
    "ctrltarget": _ctrltarget,
    "ctrltargetZ": lambda i: _ctrltarget(i, "ctrltargetZ", 1000.0),
    "controller": lambda i: _controller(i, "controller"),
    "ctrlMel": lambda i: _controller(i, "ctrlMel"),
    "posCtl": _pos_ctl,
    "pid_attitude": _pid_terms, "pid_rate": _pid_terms,
    "motor": lambda i: {f"motor.m{k + 1}{s}": float(i.pwm[k]) for k in range(4) for s in ("", "req")},
    "gyro": _sensors, "acc": _sensors, "baro": _sensors,
    "pm": _pm,
    "supervisor": _supervisor, "sys": _supervisor,
    "lighthouse": _lighthouse,
    "sim": _truth,
}  # fmt: skip
"""Log group -> the function giving its modelled variables."""


def log_values(
    vehicle: Vehicle,
    board: BoardPose,
    airborne: bool,
    names: Iterable[str],
    extra: dict[str, Callable[[], dict[str, float]]] | None = None,
) -> dict[str, float]:
    """The current value of each log variable in ``names`` (world frame, the firmware's units).
    ``extra``: group -> function for groups the server's services hold (localization)."""
    inst = Instant(vehicle, board, airborne)
    got: dict[str, float] = {}
    done: set[Callable[..., dict[str, float]]] = set()
    out: dict[str, float] = {}
    for name in names:
        if name not in got:
            group = name.split(".", 1)[0]
            if extra is not None and group in extra:
                fn_extra = extra[group]
                if fn_extra not in done:
                    done.add(fn_extra)
                    got.update(fn_extra())
                out[name] = float(got.get(name, 0.0))
                continue
            fn = GROUPS.get(group)
            if fn is not None and fn not in done:
                done.add(fn)
                got.update(fn(inst))
        out[name] = float(got.get(name, FIXED.get(name, 0.0)))
    return out
