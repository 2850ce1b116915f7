"""Firmware PID, power distribution and Mellinger: numbers and sign chains against the plant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.firmware.controller_modes import MEL_MANUAL, MEL_XY_ABS, N_MEL_SP
from magnasketch.firmware.mellinger import (
    MASS,
    N_MEL_STATE,
    mellinger_gains,
    mellinger_reset,
    mellinger_step,
)
from magnasketch.firmware.pid import (
    K_P,
    N_ATT_STATE,
    PID_PITCH,
    PID_ROLL,
    RATE_PITCH,
    RATE_ROLL,
    Lpf2p,
    Pid,
    PositionController,
    attitude_gains,
    attitude_rate_step,
    gain,
)
from magnasketch.firmware.power import distribute, hover_pwm, motor_params, pwm_to_u
from magnasketch.model.dynamics import state_derivative
from magnasketch.model.params import pack


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_pid_terms_limits_and_reset():
    pid = Pid(kp=2.0, ki=0.5, kd=0.1, dt=0.01, i_limit=0.02)
    out = pid.update(1.0, 0.0)
    # P 2*1, D -0.1*(0-0)/dt = 0, I 0.5*min(0.01, 0.02)
    assert out == pytest.approx(2.0 + 0.5 * 0.01)
    for _ in range(10):
        pid.update(1.0, 0.0)
    assert pid.integ == pytest.approx(0.02)  # clamped
    out = pid.update(1.0, 0.5)  # D on the measurement: -(0.5 - 0) / 0.01 * 0.1 = -5
    assert out == pytest.approx(2 * 0.5 - 5.0 + 0.5 * 0.02)
    pid.output_limit = 0.3
    assert pid.update(1.0, 0.0) == pytest.approx(0.3)
    pid.reset()
    assert pid.integ == 0 and pid.prev == 0


def test_lpf2p_passes_dc_and_cuts_high_frequency():
    f = Lpf2p(100.0, 20.0)
    ys = [f.apply(1.0) for _ in range(200)]
    assert ys[-1] == pytest.approx(1.0, abs=1e-6)
    f.reset()
    alt = [f.apply((-1.0) ** k) for k in range(200)]  # 50 Hz = Nyquist
    assert max(abs(v) for v in alt[-20:]) < 0.05


def test_position_controller_hover_and_signs(cfg):
    pc = PositionController(cfg.sim)
    z = np.zeros(3)
    thrust, roll, pitch = pc.update((0.0, 0.0, 0.0), (True, True, True), (0, 0, 0), z, z, 0.0)
    assert (thrust, roll, pitch) == (cfg.sim.thrust_base_pwm, 0.0, 0.0)
    # target ahead in +x: nose down, i.e. legacy pitch negative; target +y: roll negative
    _, roll, pitch = pc.update((0.01, 0.0, 0.0), (True, True, True), (0, 0, 0), z, z, 0.0)
    assert pitch == pytest.approx(-(25.0 * 2.0 * 0.01 + 1.0 * 2.0 * 0.01 * 0.01))
    assert roll == 0.0
    pc.reset()
    _, roll, pitch = pc.update((0.0, 0.5, 0.0), (True, True, True), (0, 0, 0), z, z, 0.0)
    assert roll == -cfg.sim.rp_limit_deg  # clamped at 20 deg
    # with yaw 90 deg a world +x target is body -y: roll positive
    pc.reset()
    _, roll, pitch = pc.update((0.01, 0.0, 0.0), (True, True, True), (0, 0, 0), z, z, math.pi / 2)
    assert roll > 0 and abs(pitch) < 1e-9


def test_position_mode_ignores_velocity_setpoint(cfg):
    """A full-state setpoint's velocity is overwritten by the position PID output."""
    pc1, pc2 = PositionController(cfg.sim), PositionController(cfg.sim)
    z = np.zeros(3)
    a = pc1.update((0.02, 0.0, 0.0), (True, True, True), (0.0, 0.0, 0.0), z, z, 0.0)
    b = pc2.update((0.02, 0.0, 0.0), (True, True, True), (0.5, 0.3, 0.1), z, z, 0.0)
    assert a == b


def _torques(u: np.ndarray, cfg) -> np.ndarray:
    p = pack(cfg.model.__class__(contact="none"))
    x = np.zeros(13)
    x[2], x[3] = 0.5, 1.0
    d = state_derivative(x, u, p)
    return d[10:13]


def test_power_distribution_sign_chain_matches_plant(cfg):
    mp = motor_params(cfg.sim, cfg.model.kt_N)
    pwm, u = np.zeros(4), np.zeros(4)
    base = 40000.0
    for roll, pitch, yaw, expect in [
        (2000, 0, 0, (1, 0, 0)),  # roll command -> +x angular acceleration
        (0, 2000, 0, (0, -1, 0)),  # legacy pitch positive = nose up = -y angular accel
        (0, 0, -2000, (0, 0, 1)),  # control.yaw negative (positive yaw-rate demand) -> +z
    ]:
        distribute(base, roll, pitch, yaw, pwm)
        pwm_to_u(pwm, mp, u)
        wd = _torques(u, cfg)
        k = int(np.argmax(np.abs(expect)))
        assert np.sign(wd[k]) == expect[k]
        assert np.all(np.abs(np.delete(wd, k)) < 1e-6 * abs(wd[k]) + 1e-9)


def test_power_distribution_caps_keep_differences():
    pwm = np.zeros(4)
    distribute(65000.0, 4000.0, 0.0, 0.0, pwm)
    assert pwm.max() == 65535.0
    assert pwm[2] - pwm[0] == pytest.approx(4000.0, abs=2)
    distribute(500.0, 4000.0, 0.0, 0.0, pwm)
    assert pwm.min() == 0.0


def test_rate_loop_and_yaw_chain(cfg):
    g, s = attitude_gains(cfg.sim), np.zeros(N_ATT_STATE)
    # desired roll above actual -> positive roll command; desired yaw above actual -> control.yaw < 0
    cr, cp, cy = attitude_rate_step(g, s, np.zeros(3), np.zeros(3), 5.0, 0.0, 10.0, 0.002)
    assert cr > 0 and cp == 0 and cy < 0
    # saturates at int16
    s[:] = 0
    cr, _, _ = attitude_rate_step(g, s, np.zeros(3), np.array([-2000.0, 0, 0]), 90.0, 0, 0, 0.002)
    assert cr == 32767.0


def test_hover_pwm_from_motor_curve(cfg):
    w = cfg.model.mass_kg * cfg.model.gravity_mps2
    pw = hover_pwm(cfg.sim, cfg.model.kt_N, w)
    mp, u = motor_params(cfg.sim, cfg.model.kt_N), np.zeros(4)
    pwm_to_u(np.full(4, pw), mp, u)
    assert 4 * cfg.model.kt_N * u[0] == pytest.approx(w, rel=1e-6)
    assert 36000 < pw < 50000  # heavier than a bare CF2.0: above thrustBase


def test_mellinger_hover_and_feedforward(cfg):
    assert mellinger_gains(cfg.sim, 0.034)[MASS] == cfg.sim.mel_mass_kg == 0.029  # CF_MASS
    g = mellinger_gains(dataclasses.replace(cfg.sim, mel_mass_kg=0.0), 0.034)  # model's mass
    s = np.zeros(N_MEL_STATE)
    mellinger_reset(s)
    q = np.array([1.0, 0, 0, 0])
    sp = np.zeros(N_MEL_SP)
    est = np.zeros(6)
    thrust, r, p, y = mellinger_step(g, s, q, np.zeros(3), sp, est, MEL_XY_ABS, 0.002)
    assert thrust == pytest.approx(0.034 * 9.81 * 132000, rel=1e-6)
    assert abs(r) < 1e-6 and abs(p) < 1e-6 and abs(y) < 1e-6
    # acceleration feed-forward in +x: the desired thrust tilts forward, i.e. nose down,
    # which in the legacy convention is a negative pitch command
    mellinger_reset(s)
    sp[6] = 1.0
    _, r, p, _ = mellinger_step(g, s, q, np.zeros(3), sp, est, MEL_XY_ABS, 0.002)
    assert p < -1000 and abs(r) < 1e-6


def test_roll_and_pitch_have_their_own_attitude_gains(cfg):
    g = attitude_gains(cfg.sim)
    g[gain(PID_ROLL, K_P)] = 12.0  # what a pid_attitude.roll_kp write does
    s = np.zeros(N_ATT_STATE)
    cr, cp, _ = attitude_rate_step(g, s, np.zeros(3), np.zeros(3), 5.0, 5.0, 0.0, 0.002)
    s[:] = 0
    g[gain(PID_ROLL, K_P)] = g[gain(PID_PITCH, K_P)]
    cr_same, cp_same, _ = attitude_rate_step(g, s, np.zeros(3), np.zeros(3), 5.0, 5.0, 0.0, 0.002)
    assert cp == cp_same  # the pitch loop did not see the roll gain
    assert cr > 1.5 * cr_same  # the roll loop did


def test_rate_mode_takes_the_setpoint_rate(cfg):
    g, s = attitude_gains(cfg.sim), np.zeros(N_ATT_STATE)
    # desired roll angle 30 deg but roll in rate mode at 0 deg/s: no roll command
    cr, cp, _ = attitude_rate_step(g, s, np.zeros(3), np.zeros(3), 30.0, 0.0, 0.0, 0.002,
                                   RATE_ROLL, 0.0, 0.0)  # fmt: skip
    assert cr == 0.0 and cp == 0.0
    s[:] = 0
    # pitch rate 100 deg/s (legacy sign) against a still drone: a positive pitch command
    _, cp, _ = attitude_rate_step(g, s, np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0, 0.002,
                                  RATE_PITCH, 0.0, 100.0)  # fmt: skip
    assert cp > 0


def test_mellinger_manual_mode_flies_the_setpoint_attitude_and_thrust(cfg):
    g = mellinger_gains(cfg.sim, 0.034)
    s = np.zeros(N_MEL_STATE)
    mellinger_reset(s)
    q = np.array([1.0, 0, 0, 0])
    sp = np.zeros(N_MEL_SP)
    sp[13], sp[15], sp[16] = 10.0, 30000.0, 1.0  # roll 10 deg, thrust 30000, z off
    thrust, r, p, _ = mellinger_step(g, s, q, np.zeros(3), sp, np.zeros(6), MEL_MANUAL, 0.002)
    assert thrust == 30000.0  # the setpoint's thrust, not the z loop's
    assert r > 1000 and abs(p) < 1e-6 * abs(r)  # rolls right towards +10 deg
    sp[15] = 0.0  # no thrust: motors off, the controller reset
    assert mellinger_step(g, s, q, np.zeros(3), sp, np.zeros(6), MEL_MANUAL, 0.002)[0] == 0.0
