"""Attitude-and-thrust setpoints (RPYT angle and rate modes, as decoded by
:mod:`magnasketch.firmware.rpyt`) flown by the simulator with the PID and the Mellinger
controller, in simulated time: the drone leans to the commanded angle or turns at the commanded
rate, on the thrust it is given."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.firmware import commander as fc
from magnasketch.firmware.rpyt import RpytDecoder
from magnasketch.sim.vehicle import VirtualCrazyflie

HOVER_PWM = 42538.0  # the cf21-free drone with its stylus

MODES = {"flightmode.althold": 0, "flightmode.poshold": 0, "flightmode.posSet": 0,
         "flightmode.yawMode": 2, "flightmode.stabModeRoll": 1, "flightmode.stabModePitch": 1,
         "flightmode.stabModeYaw": 0}  # fmt: skip


def _roll_pitch_deg(v: VirtualCrazyflie) -> tuple[float, float]:
    w, x, y, z = v.true_state()[3:7]
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return math.degrees(roll), math.degrees(pitch)


def _airborne(controller: str) -> VirtualCrazyflie:
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none", controller=controller)
    for _ in range(200):  # 2 s of position setpoints: up to 0.3 m
        v.setpoint_position(0.0, 0.0, 0.3, 0.0)
        v.advance(0.01)
    assert v.true_state()[2] == pytest.approx(0.3, abs=0.03)
    return v


def _fly(v: VirtualCrazyflie, dec: RpytDecoder, values: tuple, seconds: float,
         modes: dict[str, float] = MODES) -> None:  # fmt: skip
    for _ in range(int(round(seconds / 0.01))):
        tilt = math.radians(max(abs(a) for a in _roll_pitch_deg(v)))
        thrust = HOVER_PWM / math.cos(tilt) - 10000.0 * float(v.true_state()[9])  # the pilot
        sp = dec.decode((*values, int(thrust)), modes.__getitem__, v.commander.priority)
        assert sp is not None
        v.setpoint(sp)
        v.advance(0.01)


@pytest.mark.parametrize("controller", ["pid", "mellinger"])
def test_angle_mode_leans_to_the_commanded_roll_and_pitch(controller: str) -> None:
    v = _airborne(controller)
    dec = RpytDecoder()
    dec.decode((0.0, 0.0, 0.0, 0), MODES.__getitem__, v.commander.priority)  # unlock the thrust
    _fly(v, dec, (6.0, 0.0, 0.0), 0.5)
    roll, pitch = _roll_pitch_deg(v)
    assert roll == pytest.approx(6.0, abs=1.5) and abs(pitch) < 1.5
    _fly(v, dec, (0.0, 6.0, 0.0), 0.5)  # the packet's pitch: the firmware's legacy sign
    roll, pitch = _roll_pitch_deg(v)
    assert pitch == pytest.approx(-6.0, abs=1.5) and abs(roll) < 1.5
    assert abs(float(v.true_state()[9])) < 0.2 and not v.crashed


def test_rate_mode_turns_at_the_commanded_rate_and_holds() -> None:
    v = _airborne("pid")
    dec = RpytDecoder()
    rate = {**MODES, "flightmode.stabModeRoll": 0}
    dec.decode((0.0, 0.0, 0.0, 0), rate.__getitem__, v.commander.priority)
    _fly(v, dec, (15.0, 0.0, 0.0), 0.4, rate)
    assert math.degrees(v.true_state()[10]) == pytest.approx(15.0, abs=3.0)
    roll = _roll_pitch_deg(v)[0]
    _fly(v, dec, (0.0, 0.0, 0.0), 0.3, rate)
    assert _roll_pitch_deg(v)[0] == pytest.approx(roll, abs=1.5)
    # a yaw rate of 30 deg/s (the packet's sign is inverted: the firmware turns the other way)
    w0 = float(np.degrees(v.true_state()[12]))
    _fly(v, dec, (0.0, 0.0, 30.0), 0.6, rate)
    assert math.degrees(v.true_state()[12]) - w0 == pytest.approx(-30.0, abs=6.0)


def test_zero_thrust_is_motors_off_and_resets_the_controller() -> None:
    v = _airborne("pid")
    dec = RpytDecoder()
    sp = dec.decode((5.0, 0.0, 0.0, 0), MODES.__getitem__, v.commander.priority)
    assert sp is not None and sp.kind == fc.RPYT and sp.thrust == 0
    v.setpoint(sp)
    v.advance(0.05)
    assert not v.motors().any() and not v.att_state.any()


def test_the_pid_terms_are_logged() -> None:
    from magnasketch.board import BoardPose
    from magnasketch.crtp.firmware_log import log_values

    v = _airborne("pid")
    dec = RpytDecoder()
    dec.decode((0.0, 0.0, 0.0, 0), MODES.__getitem__, v.commander.priority)
    _fly(v, dec, (6.0, 0.0, 0.0), 0.01)  # one frame of a 6 deg roll step: still level
    names = [f"pid_attitude.roll_out{t}" for t in ("P", "I", "D", "FF")]
    names += ["pid_attitude.pitch_outP", "pid_attitude.yaw_outD", "pid_rate.roll_outP"]
    got = log_values(v, BoardPose(), True, names)
    roll = _roll_pitch_deg(v)[0]
    assert got["pid_attitude.roll_outP"] == pytest.approx(6.0 * (6.0 - roll), rel=0.05)
    assert got["pid_attitude.roll_outFF"] == 0.0  # kff 0 by default
    assert abs(got["pid_attitude.pitch_outP"]) < 0.1 * got["pid_attitude.roll_outP"]
    assert got["pid_rate.roll_outP"] > 0  # the rate loop pushes the same way
    v.set_param("pid_attitude.roll_kff", 1.0)
    assert log_values(v, BoardPose(), True, ["pid_attitude.roll_outFF"])[
        "pid_attitude.roll_outFF"] == pytest.approx(6.0)  # fmt: skip


@pytest.mark.parametrize(("max_delta", "lo", "hi"), [(0.0, 70.0, 110.0), (5.0, 10.0, 50.0)])
def test_yaw_max_delta_keeps_the_desired_yaw_near_the_current(max_delta: float, lo: float,
                                                              hi: float) -> None:  # fmt: skip
    v = _airborne("pid")
    v.set_param("pid_attitude.yawMaxDelta", max_delta)
    w, _, _, z = v.true_state()[3:7]
    yaw0 = math.degrees(2 * math.atan2(z, w))
    for _ in range(100):  # 1 s at 90 deg/s of yaw rate, holding the place
        v.setpoint(fc.velocity_world(np.zeros(3), math.radians(90.0)))
        v.advance(0.01)
    w, _, _, z = v.true_state()[3:7]
    turned = math.remainder(math.degrees(2 * math.atan2(z, w)) - yaw0, 360.0)
    assert lo < turned < hi
