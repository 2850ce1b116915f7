"""High-level planner and commander semantics: preemption, hand-back, stop, watchdog."""

from __future__ import annotations

import numpy as np
import pytest

from magnasketch.firmware.commander import (
    FULL_STATE,
    HIGHLEVEL,
    LEVEL,
    NULL,
    PRIO_CRTP,
    PRIO_HIGHLEVEL,
    Commander,
    Setpoint,
)
from magnasketch.firmware.hl_planner import FLYING, IDLE, Planner


def test_go_to_is_smooth_and_ends_at_rest():
    pl = Planner()
    pl.tell_state(np.zeros(3), np.zeros(3), 0.0)
    assert pl.go_to((0.3, -0.1, 0.2), 0.0, 2.0, t=1.0)
    p, v, a, _ = pl.evaluate(1.0)
    assert np.allclose(p, 0) and np.allclose(v, 0)
    p, v, a, _ = pl.evaluate(3.0)
    assert np.allclose(p, [0.3, -0.1, 0.2]) and np.allclose(v, 0, atol=1e-9)
    assert np.allclose(a, 0, atol=1e-8)
    # symmetric 7th-order rest-to-rest profile: half way at mid-time, peak speed 35/16 d/T
    p, v, _, _ = pl.evaluate(2.0)
    assert np.allclose(p, [0.15, -0.05, 0.1])
    assert np.linalg.norm(v) == pytest.approx(35 / 16 * np.linalg.norm([0.3, -0.1, 0.2]) / 2)
    # holds the goal after the end
    assert np.allclose(pl.evaluate(10.0)[0], [0.3, -0.1, 0.2])


def test_go_to_starts_from_current_setpoint_with_its_velocity():
    pl = Planner()
    pl.tell_state(np.zeros(3), np.zeros(3), 0.0)
    pl.go_to((1.0, 0.0, 0.0), 0.0, 2.0, t=0.0)
    p_mid, v_mid, a_mid, _ = pl.evaluate(1.0)
    pl.go_to((0.0, 0.0, 0.0), 0.0, 2.0, t=1.0)  # reverse mid-flight
    p, v, a, _ = pl.evaluate(1.0)
    assert np.allclose(p, p_mid) and np.allclose(v, v_mid) and np.allclose(a, a_mid)


def test_takeoff_refused_while_flying_and_land_stops():
    pl = Planner()
    pl.tell_state(np.array([0.1, 0.2, 0.0]), np.zeros(3), 0.0)
    assert pl.takeoff(0.3, 1.0, t=0.0)
    assert pl.state == FLYING
    assert not pl.takeoff(0.5, 1.0, t=0.5)
    assert np.allclose(pl.evaluate(1.0)[0], [0.1, 0.2, 0.3])
    pl.land(0.0, 1.0, t=2.0)
    assert pl.evaluate(2.5) is not None
    assert pl.evaluate(3.01) is None  # landed: stopped, motors off
    assert pl.state == IDLE


def _hover(cmd: Commander, t: float) -> None:
    cmd.tell_state(np.zeros(3), np.zeros(3), 0.0)
    cmd.planner.takeoff(0.3, 1.0, t)


def test_lowlevel_preempts_and_notify_hands_back():
    cmd = Commander()
    _hover(cmd, 0.0)
    assert cmd.step(0.5).kind == HIGHLEVEL and cmd.priority == PRIO_HIGHLEVEL
    ll = Setpoint(FULL_STATE, pos=np.array([0.0, 0.0, 0.3]))
    assert cmd.set_lowlevel(ll, 1.0)
    assert cmd.priority == PRIO_CRTP and cmd.planner.state == IDLE  # HL stopped
    assert cmd.step(1.01).kind == FULL_STATE
    # a high-level go_to without notify does not take over while streaming
    cmd.planner.go_to((0.1, 0.0, 0.3), 0.0, 1.0, 1.02)
    cmd.set_lowlevel(ll, 1.02)
    assert cmd.step(1.03).kind == FULL_STATE
    cmd.tell_state(np.array([0.0, 0.0, 0.3]), np.zeros(3), 0.0)  # the estimate, every 10 ms
    cmd.notify_setpoint_stop(100, 1.05)
    cmd.planner.go_to((0.1, 0.0, 0.3), 0.0, 1.0, 1.05)
    sp = cmd.step(1.06)
    assert sp.kind == HIGHLEVEL and np.allclose(sp.pos, [0, 0, 0.3], atol=1e-3)


def test_notify_without_highlevel_command_stops_the_motors_at_once():
    """The streamed setpoint stopped the planner; once notify-stop relaxes the priority the
    stopped planner writes 'motors off' (remain-valid is ignored): send the high-level command
    first."""
    cmd = Commander()
    ll = Setpoint(FULL_STATE, pos=np.array([0.0, 0.0, 0.3]))
    cmd.set_lowlevel(ll, 5.0)
    cmd.notify_setpoint_stop(200, 5.0)
    assert cmd.step(5.01).kind == NULL and not cmd.locked
    cmd.set_lowlevel(ll, 6.0)
    cmd.planner.land(0.0, 1.0, 6.0)
    cmd.notify_setpoint_stop(0, 6.0)
    assert cmd.step(6.01).kind == HIGHLEVEL  # the landing takes over


def test_watchdog_levels_then_cuts():
    cmd = Commander()
    ll = Setpoint(FULL_STATE, pos=np.array([0.1, 0.0, 0.3]))
    cmd.set_lowlevel(ll, 1.0)
    assert cmd.step(1.4).kind == FULL_STATE
    sp = cmd.step(1.6)
    assert sp.kind == LEVEL and sp.pos[2] == 0.3 and sp.mode[0] == "off"
    assert cmd.step(3.1).kind == NULL
    assert cmd.locked  # shut down while commanded to fly: locked until reboot
    assert not cmd.set_lowlevel(ll, 3.2)
    assert cmd.step(3.21).kind == NULL


def test_idle_drone_is_not_locked_by_the_watchdog():
    cmd = Commander()
    assert cmd.step(10.0).is_null and not cmd.locked
    cmd.tell_state(np.zeros(3), np.zeros(3), 0.0)
    cmd.planner.takeoff(0.3, 1.0, 10.0)
    assert cmd.step(10.5).kind == HIGHLEVEL


def test_stop_setpoint_is_null_and_modes_differ():
    cmd = Commander()
    cmd.set_lowlevel(Setpoint(NULL), 0.0)
    assert cmd.step(0.01).is_null
    assert Setpoint(FULL_STATE).mode != Setpoint(HIGHLEVEL).mode  # handover resets the PIDs
    assert Setpoint("position").mode == Setpoint(HIGHLEVEL).mode
