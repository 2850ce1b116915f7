"""The ``hlCommander.*`` parameters reach the high-level commander: ``vtoff`` / ``vland`` are the
take-off and landing velocities of the "with velocity" commands sent with velocity 0,
``groupmask`` the drone's groups; a reboot restores the defaults (they are not persistent)."""

from __future__ import annotations

import pytest

from magnasketch.config import load_config
from magnasketch.sim.vehicle import VirtualCrazyflie


def _plan_s(v: VirtualCrazyflie) -> float:
    """How long the planner's current plan lasts from now (s)."""
    end = v.commander.planner._t_end
    assert end is not None
    return end - v.t


def test_vtoff_vland_and_groupmask_parameters() -> None:
    v = VirtualCrazyflie(load_config(), noise="none")
    z = float(v.commander.planner.current(v.t).pos[2])
    v.set_param("hlCommander.vtoff", 0.25)
    assert v.hl_command(lambda hl, t: hl.takeoff_with_velocity(0.5, False, None, 0.0, t)) == 0
    v.advance(0.01)
    assert _plan_s(v) == pytest.approx((0.5 - z) / 0.25, abs=0.02)  # velocity 0: vtoff
    v.advance(_plan_s(v) + 0.5)
    v.set_param("hlCommander.vland", 0.1)
    v.hl_command(lambda hl, t: hl.land_with_velocity(0.2, True, None, 0.0, t))  # 0.2 m down
    v.advance(0.01)
    assert _plan_s(v) == pytest.approx(0.2 / 0.1, abs=0.02)
    v.set_param("hlCommander.groupmask", 0b0100)
    assert v.high_level.group_mask == 0b0100
    assert v.high_level.in_group(0b0110) and not v.high_level.in_group(0b0011)
    v.reboot()
    assert v.high_level.takeoff_velocity == v.high_level.landing_velocity == 0.5
    assert v.high_level.group_mask == 0
