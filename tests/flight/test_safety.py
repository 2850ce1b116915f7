"""Pre-flight refusals (each with a message naming the setting) and in-flight limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import figure8, with_pos

from magnasketch.board import BoardPose
from magnasketch.config import load_config
from magnasketch.errors import UserError
from magnasketch.flight.backend import Telemetry
from magnasketch.flight.preflight import positioning_ok
from magnasketch.flight.safety import (
    FlightMonitor,
    check_start,
    check_trajectory,
)
from magnasketch.trajectory import Trajectory

CFG = load_config()


def test_figure8_passes_with_the_right_plan() -> None:
    traj = figure8(duration_s=4.0, a_m=0.08)
    plan = check_trajectory(traj, CFG, BoardPose())
    w = 2 * math.pi / 4.0
    # |v| peaks where both components peak: at t = 0, a*w*sqrt(1 + 1)
    assert plan.max_speed_mps == pytest.approx(0.08 * w * math.sqrt(2), rel=0.01)
    assert plan.n_setpoints == len(traj) and plan.dt_s == pytest.approx(0.01)
    assert plan.volume_min_m[0] == pytest.approx(-0.08, abs=1e-3)
    assert plan.pen_down_fraction == 1.0
    assert any("max speed" in line for line in plan.lines())


def test_world_volume_uses_the_board_pose() -> None:
    traj = figure8()
    plan = check_trajectory(traj, CFG, BoardPose((0.5, 0.0, 0.2)))
    assert plan.volume_max_m[0] == pytest.approx(0.58, abs=1e-3)
    assert plan.volume_min_m[2] == pytest.approx(0.2, abs=1e-6)
    with pytest.raises(UserError, match="flight volume"):
        check_trajectory(traj, CFG, BoardPose((0.95, 0.0, 0.0)))
    with pytest.raises(UserError, match="flight volume"):  # take-off from outside
        check_trajectory(traj, CFG, BoardPose(), start_world_m=np.array([0.0, 0.0, 0.9]))


def test_refuses_drawing_off_the_board() -> None:
    traj = figure8()
    with pytest.raises(UserError, match="outside the 0.4 x 0.3 m board"):
        check_trajectory(with_pos(traj, traj.pos + [0.15, 0, 0]), CFG, BoardPose())


def test_refuses_too_fast_and_too_tilted() -> None:
    fast = figure8(duration_s=1.0, a_m=0.15)
    with pytest.raises(UserError, match="max_speed_mps"):
        check_trajectory(fast, CFG, BoardPose())
    traj = figure8()
    x = traj.x.copy()
    x[100:110, 3:7] = [math.cos(math.radians(15)), math.sin(math.radians(15)), 0, 0]  # 30 deg roll
    with pytest.raises(UserError, match="tilts 30.0 deg"):
        check_trajectory(Trajectory(traj.t, x, traj.acc, traj.u), CFG, BoardPose())
    acc = traj.acc.copy()
    acc[5] = [9.8, 0, 0]  # a 45 degree thrust direction
    with pytest.raises(UserError, match="max_tilt_deg"):
        check_trajectory(Trajectory(traj.t, traj.x, acc, traj.u), CFG, BoardPose())


def test_refuses_malformed_values() -> None:
    traj = figure8()
    x = traj.x.copy()
    x[3, 0] = np.nan
    with pytest.raises(UserError, match="NaN"):
        check_trajectory(Trajectory(traj.t, x, traj.acc, traj.u), CFG, BoardPose())
    x = traj.x.copy()
    x[:, 3:7] *= 2
    with pytest.raises(UserError, match="unit length"):
        check_trajectory(Trajectory(traj.t, x, traj.acc, traj.u), CFG, BoardPose())
    slow = Trajectory(traj.t * 20, traj.x, traj.acc, traj.u)
    with pytest.raises(UserError, match="resample"):
        check_trajectory(slow, CFG, BoardPose())
    with pytest.raises(UserError, match="below the board"):
        check_trajectory(with_pos(traj, traj.pos - [0, 0, 0.05]), CFG, BoardPose())
    mm = with_pos(traj, traj.pos * 1000)  # millimetres by mistake
    with pytest.raises(UserError):
        check_trajectory(mm, CFG, BoardPose())


def test_live_start_checks() -> None:
    check_start(np.zeros(3), 4.0, CFG)
    with pytest.raises(UserError, match="battery at 3.30 V"):
        check_start(np.zeros(3), 3.3, CFG)
    with pytest.raises(UserError, match="leaves the flight volume"):
        check_start(np.array([1.5, 0.0, 0.0]), 4.0, CFG)


def test_a_position_fix_needs_small_position_variances_and_base_stations() -> None:
    good = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5), lh_status=2, lh_active=3)
    assert positioning_ok(good, 1e-3) is None
    mocap = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5))  # no Lighthouse deck
    assert positioning_ok(mocap, 1e-3) is None
    reset = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.array([100.0, 100.0, 1.0]))
    assert "position variance 1e+02" in (positioning_ok(reset, 1e-3) or "")
    blind = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5), lh_status=0, lh_active=0)
    assert "no Lighthouse base station" in (positioning_ok(blind, 1e-3) or "")
    assert "not estimating" in (positioning_ok(
        Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5), lh_status=1, lh_active=1), 1e-3
    ) or "")  # fmt: skip


def test_monitor_lands_when_the_fix_is_lost_for_a_while() -> None:
    mon = FlightMonitor(CFG)
    blind = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5), lh_status=0, lh_active=0)
    good = Telemetry(t_s=0.0, pos=np.zeros(3), var=np.full(3, 1e-5), lh_status=2, lh_active=3)
    assert mon.fault(0.0, np.zeros(3), 4.0, blind) is None  # a dropout is not enough
    assert mon.fault(0.1, np.zeros(3), 4.0, good) is None
    assert mon.fault(0.2, np.zeros(3), 4.0, blind) is None
    fault = mon.fault(0.2 + CFG.flight.positioning_timeout_s, np.zeros(3), 4.0, blind)
    assert "position fix lost: no Lighthouse base station" in (fault or "")


def test_monitor_needs_sustained_low_battery_and_flags_volume() -> None:
    mon = FlightMonitor(CFG)
    assert mon.fault(0.0, np.zeros(3), 3.3) is None  # a dip is not enough
    assert mon.fault(0.2, np.zeros(3), 4.0) is None
    assert mon.fault(0.3, np.zeros(3), 3.3) is None
    assert "battery low" in (mon.fault(0.9, np.zeros(3), 3.3) or "")
    assert "left the flight volume" in (FlightMonitor(CFG).fault(0, np.array([0, 0, 1.2]), 4) or "")


def test_landing_point_must_be_inside_the_volume() -> None:
    cfg = load_config(overrides={"flight": {"land_at_takeoff": False, "landing_xy_m": [1.5, 0.0]}})
    with pytest.raises(UserError, match="flight volume"):
        check_trajectory(figure8(), cfg, BoardPose())
