"""Stock cflib, used the way its example scripts do, against the virtual Crazyflie over UDP."""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crazyflie.syncLogger import SyncLogger
from cflib.positioning.position_hl_commander import PositionHlCommander
from standin import KinematicStandIn

from magnasketch.board import BoardPose
from magnasketch.config import load_config

logging.getLogger("cflib.crazyflie.toccache").setLevel(logging.ERROR)


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _connect(uri: str) -> SyncCrazyflie:
    return SyncCrazyflie(uri, cf=Crazyflie(rw_cache=None))


def test_sync_logger_and_params_with_a_board_offset(serve) -> None:  # noqa: ANN001
    board = BoardPose((0.5, -0.2, 0.3), 0.0)
    v = KinematicStandIn(load_config(), noise="none", start_xy=(0.05, 0.02))
    srv = serve(v, board=board)
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        assert scf.cf.param.get_value("sim.virtual") == "1"
        scf.cf.param.set_value("stabilizer.controller", "2")
        assert srv.wait_for(lambda: v.get_param("stabilizer.controller") == 2.0, 2.0)
        lc = LogConfig("est", 10)
        for n in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "pm.vbat"):
            lc.add_variable(n)
        got, stamps = [], []
        with SyncLogger(scf, lc) as logger:
            for ts, data, _ in logger:
                got.append(data)
                stamps.append(ts)
                if len(got) == 20:
                    break
    last = got[-1]
    # a real drone reports the positioning frame: board pose applied
    assert last["stateEstimate.x"] == pytest.approx(0.55, abs=1e-6)
    assert last["stateEstimate.y"] == pytest.approx(-0.18, abs=1e-6)
    assert last["stateEstimate.z"] == pytest.approx(0.3, abs=1e-6)
    assert last["pm.vbat"] == pytest.approx(4.1, abs=1e-3)
    assert np.median(np.diff(stamps)) == pytest.approx(10, abs=1)  # 10 ms blocks, firmware ms


def test_position_hl_commander_take_off_go_to_land(serve) -> None:  # noqa: ANN001
    v = KinematicStandIn(load_config(), noise="none")
    srv = serve(v)
    with _connect(srv.uri) as scf:
        with PositionHlCommander(scf, default_height=0.2, default_velocity=1.0) as pc:
            assert srv.airborne()
            pc.go_to(0.1, -0.05)
            time.sleep(0.3)
            np.testing.assert_allclose(v.pos, [0.1, -0.05, 0.2], atol=0.01)
        assert srv.wait_for(lambda: v.pos[2] < 0.005, 2.0)
    assert srv.record.kinds()[:4] == ["hl_takeoff", "hl_go_to", "hl_land", "hl_stop"]
    assert srv.record.motors_off_in_air() == [] and not v.crashed


def test_full_state_stream_then_handover(serve) -> None:  # noqa: ANN001
    v = KinematicStandIn(load_config(), noise="none")
    srv = serve(v)
    with _connect(srv.uri) as scf:
        cf = scf.cf
        cf.high_level_commander.takeoff(0.2, 0.4)
        time.sleep(0.6)
        for k in range(60):  # 0.6 s of full-state setpoints, x moving at 0.1 m/s
            x = 0.001 * k
            cf.commander.send_full_state_setpoint([x, 0, 0.2], [0.1, 0, 0], [0, 0, 0],
                                                  [0, 0, 0, 1], 0, 0, 0)  # fmt: skip
            time.sleep(0.01)
        cf.high_level_commander.go_to(0.06, 0.0, 0.25, 0.0, 0.5)
        cf.commander.send_notify_setpoint_stop(100)
        time.sleep(0.8)
        assert v.pos[2] == pytest.approx(0.25, abs=0.01) and not v.crashed
        cf.high_level_commander.land(0.0, 0.5)
        time.sleep(0.8)
    assert srv.record.count("full_state") >= 55
    assert srv.record.motors_off_in_air() == []


def test_a_stop_setpoint_in_the_air_is_caught(serve) -> None:  # noqa: ANN001
    """The record catches the paper's mistake: send_stop_setpoint while flying."""
    v = KinematicStandIn(load_config(), noise="none")
    srv = serve(v)
    with _connect(srv.uri) as scf:
        scf.cf.high_level_commander.takeoff(0.2, 0.3)
        time.sleep(0.5)
        scf.cf.commander.send_stop_setpoint()
        assert srv.wait_for(lambda: v.crashed, 2.0)
    bad = srv.record.motors_off_in_air()
    assert [b.kind for b in bad] == ["stop"]
