"""The Vehicle contract: the simulator and the kinematic stand-in answer every call of it, with
the same parameters, so the CRTP server and the in-process backend call them without probing."""

from __future__ import annotations

import inspect

import pytest
from standin import KinematicStandIn

from magnasketch.config import load_config
from magnasketch.firmware import commander as fc
from magnasketch.firmware.interface import Vehicle
from magnasketch.firmware.supervisor import CAN_FLY, HL_ACTIVE, IS_FLYING
from magnasketch.sim.vehicle import VirtualCrazyflie

CALLS = sorted(n for n, f in vars(Vehicle).items() if inspect.isfunction(f) and n[0] != "_")
ATTRIBUTES = sorted({*Vehicle.__annotations__, "t"})


def _parameters(fn: object) -> list[str]:
    return list(inspect.signature(fn).parameters)  # type: ignore[arg-type]


@pytest.mark.parametrize("make", [VirtualCrazyflie, KinematicStandIn])
def test_every_call_of_the_contract_is_there_with_its_parameters(make: type) -> None:
    v = make(load_config())
    for name in CALLS:
        assert _parameters(getattr(v, name)) == _parameters(getattr(Vehicle, name))[1:], name
    for name in ATTRIBUTES:
        assert hasattr(v, name), name


def test_the_stand_in_reports_a_ready_drone_and_its_plan() -> None:
    v = KinematicStandIn(load_config(), noise="none")
    assert v.supervisor_info() & CAN_FLY and not v.supervisor_info() & (IS_FLYING | HL_ACTIVE)
    assert v.hl_takeoff(0.2, 1.0) == 0
    v.advance(1.2)
    assert v.supervisor_info() & IS_FLYING and v.supervisor_info() & HL_ACTIVE
    v.emergency_stop()
    assert v.crashed and not v.crash_recovery()


def test_the_stand_in_flies_generic_setpoints_and_high_level_commands() -> None:
    """``setpoint`` and ``hl_command`` are in the contract: the stand-in flies a velocity
    setpoint's axes and a spiral of the firmware's high-level commander."""
    v = KinematicStandIn(load_config(), noise="none")
    for _ in range(100):  # 1 s of 0.1 m/s along x, z held at 0.2 m (hover: body-frame x/y)
        v.setpoint(fc.hover(0.1, 0.0, 0.0, 0.2))
        v.advance(0.01)
    assert v.true_state()[0] == pytest.approx(0.1, abs=0.03)
    assert v.true_state()[2] == pytest.approx(0.2, abs=0.01)
    v.notify_setpoint_stop()
    x0 = v.true_state()[0:3].copy()
    assert v.hl_command(lambda hl, t: hl.planner.go_to(x0 + [0.0, 0.1, 0.0], 0.0, 1.0, t)) == 0
    assert v.supervisor_info() & HL_ACTIVE
    v.advance(1.5)
    assert v.true_state()[1] == pytest.approx(x0[1] + 0.1, abs=0.005)
    v.setpoint(fc.Setpoint(fc.RPYT, thrust=0.0))  # an RPYT zero: motors off
    assert not v.motors().any()
