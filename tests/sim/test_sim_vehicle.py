"""Physical sanity of the virtual Crazyflie: hover, PID step, free fall, ink, watchdog, crash."""

from __future__ import annotations

import math

import numpy as np
import pytest

from magnasketch.config import load_config
from magnasketch.firmware.power import hover_pwm
from magnasketch.flightlog import FLIGHTLOG_HEADER
from magnasketch.sim.vehicle import VirtualCrazyflie, quantize_full_state


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def hovering(cfg, controller="pid", noise="none", z=0.3, seed=0, **kw) -> VirtualCrazyflie:
    cf = VirtualCrazyflie(cfg, controller=controller, noise=noise, seed=seed, **kw)
    cf.hl_takeoff(z, 2.0)
    cf.advance(8.0)
    return cf


@pytest.mark.parametrize("controller", ["pid", "mellinger"])
def test_hover_holds_position_near_hover_command(cfg, controller):
    cf = hovering(cfg, controller)
    assert cf.status == "ok"
    xs = []
    for _ in range(200):
        cf.advance(0.01)
        xs.append(cf.true_state()[:3])
    xs = np.array(xs)
    assert np.abs(xs[:, :2]).max() < 0.002
    # z: the stock PID winds its integrators up while standing on the floor (thrustBase 36000 is
    # below this heavier drone's hover thrust) and the z integrator (kp/ki = 4 s) bleeds the
    # take-off overshoot off slowly
    assert np.abs(xs[:, 2] - 0.3).max() < 0.025
    assert abs(xs[-1, 2] - xs[0, 2]) < 0.01
    w = cfg.model.mass_kg * cfg.model.gravity_mps2
    assert cf.motors() == pytest.approx(hover_pwm(cfg.sim, cfg.model.kt_N, w) / 65535, rel=0.02)


def _cascade_step(cfg, step: float, T: float) -> np.ndarray:
    """The firmware's xy gains as a linear cascade: pos P -> vel PI -> attitude PI -> ideal rate,
    with the hover rotor drag as linear damping."""
    s, m = cfg.sim, cfg.model
    omega = 4 * math.sqrt(m.mass_kg * m.gravity_mps2 / 4 / m.rotor_thrust_coef_N_s2)
    damp = m.rotor_drag_kg_per_rad * omega / m.mass_kg
    x = v = th = ia = iv = thsp = rate = 0.0
    out = []
    for k in range(int(T / 0.001)):
        if k % 10 == 0:
            ev = s.pid_pos_xy[0] * (step - x) - v
            iv += ev * 0.01
            thsp = min(max(s.pid_vel_xy[0] * ev + s.pid_vel_xy[1] * iv, -20), 20)
            out.append(x)
        if k % 2 == 0:
            e = thsp - math.degrees(th)
            ia += e * 0.002
            rate = math.radians(s.pid_att_rp[0] * e + s.pid_att_rp[1] * ia)
        th += rate * 0.001
        v += (9.81 * math.tan(th) - damp * v) * 0.001
        x += v * 0.001
    return np.array(out)


def _rise_overshoot(y: np.ndarray, s: float) -> tuple[float, float]:
    t = np.arange(len(y)) * 0.01
    return float(t[np.argmax(y >= 0.9 * s)] - t[np.argmax(y >= 0.1 * s)]), float(y.max() / s - 1)


def test_pid_step_settles_as_the_gains_predict(cfg):
    cf = hovering(cfg)
    x0 = cf.true_state()[0]
    ys = []
    for _ in range(400):
        cf.setpoint_position(0.1, 0.0, 0.3, 0.0)
        cf.advance(0.01)
        ys.append(cf.true_state()[0] - x0)
    rise, over = _rise_overshoot(np.array(ys), 0.1)
    rise_p, over_p = _rise_overshoot(_cascade_step(cfg, 0.1, 4.0), 0.1)
    assert 0.4 < rise_p < 1.2
    assert rise == pytest.approx(rise_p, rel=0.15)
    assert over == pytest.approx(over_p, abs=0.04)
    assert abs(ys[-1] - 0.1) < 0.003


def test_stop_setpoint_in_the_air_falls(cfg):
    cf = hovering(cfg, z=0.5)
    z0, vz0 = cf.true_state()[2], cf.true_state()[9]
    cf.setpoint_stop()
    t, tau = 0.15, cfg.sim.motor_tau_s
    cf.advance(t)
    drop = z0 + vz0 * t - cf.true_state()[2]
    assert cf.motors().max() == 0.0
    # free fall once the propellers have spun down (first-order lag tau)
    assert 0.5 * 9.8 * (t - tau) ** 2 - 0.003 < drop < 0.5 * 9.8 * t**2
    cf.advance(0.5)
    assert cf.crashed and "too fast" in cf.status  # ~3 m/s onto the board


def test_watchdog_cuts_motors_two_seconds_after_streaming_stops(cfg):
    cf = hovering(cfg)
    for _ in range(50):
        cf.setpoint_position(0.0, 0.0, 0.3, 0.0)
        cf.advance(0.01)
    cf.advance(1.0)
    assert cf.motors().min() > 0.3  # levelled, still flying
    # the switch to level mode resets the PIDs: a z dip while the integrators rebuild
    assert 0.15 < cf.true_state()[2] < 0.31
    cf.advance(1.1)
    assert cf.motors().max() == 0.0
    assert cf.status.startswith("locked")
    for _ in range(50):  # locked: later setpoints are ignored
        cf.setpoint_position(0.0, 0.0, 0.3, 0.0)
        cf.advance(0.01)
    assert cf.motors().max() == 0.0


def _drag(cfg, z: float) -> VirtualCrazyflie:
    cf = hovering(cfg, z=0.1, start_xy=(-0.06, 0.0))
    cf.hl_go_to(-0.06, 0.0, z, 0.0, 2.0)
    cf.advance(4.0)
    for k in range(500):  # 0.12 m at 4 cm/s, then hold the end
        cf.setpoint_position(-0.06 + 0.12 * min(k, 299) / 299, 0.0, z, 0.0)
        cf.advance(0.01)
    return cf


def _ink_along(cf: VirtualCrazyflie, xs: np.ndarray) -> np.ndarray:
    img, res, (x0, _, _, y1) = cf.board.img, cf.board.res, cf.board.extent
    cols = ((xs - x0) / res).astype(int)
    row = int((y1 - 0.0) / res)
    band = img[row - 10 : row + 11, :]  # +- 2.5 mm around y = 0
    return band[:, cols].any(axis=0)


def test_stylus_pressed_and_dragged_leaves_a_continuous_line(cfg):
    cf = _drag(cfg, -0.003)
    assert cf.status == "ok"
    c = cf.contact()
    assert c["inking"] and c["normal_force_N"] > 0
    inked = _ink_along(cf, np.linspace(-0.04, 0.04, 161))
    assert inked.all()


def test_lifted_two_centimetres_leaves_no_ink(cfg):
    cf = _drag(cfg, 0.02)
    assert not cf.contact()["inking"]
    inked = _ink_along(cf, np.linspace(-0.04, 0.04, 161))
    assert not inked.any()


def test_estimate_noise_and_telemetry(cfg):
    cf = hovering(cfg, noise="lighthouse", seed=3)
    e0 = cf.estimate()
    ests, trues = [], []
    for _ in range(300):
        cf.advance(0.01)
        e = cf.estimate()
        ests.append([e["stateEstimate.x"], e["stateEstimate.y"], e["stateEstimate.z"]])
        trues.append(cf.true_state()[:3])
    d = np.diff(np.array(ests) - np.array(trues), axis=0)
    jitter = float(np.sqrt((d**2).mean()))
    assert 0.0005 < jitter < 0.0009  # ~0.7 mm RMS step to step
    assert set(e0) >= {"stateEstimate.qw", "kalman.varPX", "pm.vbat"}
    assert 3.0 < e0["pm.vbat"] < 4.2
    row = cf.log_row("hold")
    assert len(row) == len(FLIGHTLOG_HEADER) and row[1] == 4.0


def test_battery_sags_while_flying(cfg):
    cf = hovering(cfg)
    v1 = cf.vbat
    cf.advance(20.0)
    assert cf.vbat < v1 - 0.01


def test_params_and_controller_switch(cfg):
    cf = VirtualCrazyflie(cfg, noise="none")
    assert cf.get_param("stabilizer.controller") == 1
    cf.set_param("stabilizer.controller", 2)
    assert cf.controller == "mellinger"
    cf.set_param("kalman.resetEstimation", 1)
    assert cf.get_param("kalman.resetEstimation") == 0
    assert cf.estimate()["kalman.varX"] == 100.0  # the firmware's reset, clamped
    cf.advance(3.0)
    assert cf.estimate()["kalman.varX"] < 1e-5
    with pytest.raises(KeyError):
        cf.get_param("nope.nothing")


def test_quantize_full_state_truncates_to_int16_mm():
    pos, vel, acc, q, w = quantize_full_state(
        np.array([0.12345, -0.0019, 40.0]), np.array([0.0005, 0, 0]), np.zeros(3),
        np.array([0.0, 0.0, 0.3826834, 0.9238795]), np.array([1.2345, 0, 0]),
    )  # fmt: skip
    assert pos.tolist() == [0.123, -0.001, 32.767]
    assert vel[0] == 0.0 and w[0] == 1.234
    assert np.linalg.norm(q) == pytest.approx(1.0)
    assert np.allclose(q, [0, 0, 0.3826834, 0.9238795], atol=2e-3)


def test_board_offset_raises_the_surface(cfg):
    a = VirtualCrazyflie(cfg, noise="none")
    b = VirtualCrazyflie(cfg, noise="none", board_offset_m=0.01)
    a.advance(0.05)
    b.advance(0.05)
    assert b.true_state()[2] - a.true_state()[2] == pytest.approx(0.01)  # stands on that board
    assert b.contact()["normal_force_N"] == pytest.approx(a.contact()["normal_force_N"])
    # hovering at z = 0 (stylus just touching the nominal board) presses into the raised one
    for cf in (a, b):
        cf.hl_takeoff(0.1, 2.0)
        cf.advance(6.0)
        cf.hl_go_to(0.0, 0.0, 0.0, 0.0, 2.0)
        cf.advance(6.0)
    # (the stock z PID is soft next to the 20 N/m arm: only its integrators push in, slowly)
    assert b.contact()["normal_force_N"] > a.contact()["normal_force_N"] + 0.015
