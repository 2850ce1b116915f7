"""External positions and poses (cflib ``cf.extpos``) fused into the virtual Crazyflie's estimate
as the firmware's Kalman filter fuses them: followed in a motion-capture-only setup, outweighed
by the Lighthouse (1 mm) at the default 1 cm SD, weighed equally at 1 mm."""

from __future__ import annotations

import math
import struct
import time

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crazyflie.syncLogger import SyncLogger
from cflib.crtp.crtpstack import CRTPPacket, CRTPPort

from magnasketch.board import BoardPose
from magnasketch.config import load_config
from magnasketch.crtp.codec import compress_quat
from magnasketch.crtp.localization import MY_ID
from magnasketch.sim.vehicle import VirtualCrazyflie

BOARD = BoardPose((0.3, -0.1, 0.05), math.radians(20))
OFFSET = np.array([0.03, -0.02, 0.01])  # world frame, m: where the "mocap" says the drone is


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _world_truth(v: VirtualCrazyflie) -> np.ndarray:
    return BOARD.pos_to_world(v.true_state()[0:3])


def _stream(cf: Crazyflie, v: VirtualCrazyflie, seconds: float, pose: bool = False) -> None:
    """What a motion capture system sends at 100 Hz: the true position, shifted by OFFSET."""
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        p = _world_truth(v) + OFFSET
        if pose:  # level, facing the board's yaw
            cf.extpos.send_extpose(*p, 0.0, 0.0, math.sin(BOARD.yaw_rad / 2),
                                   math.cos(BOARD.yaw_rad / 2))  # fmt: skip
        else:
            cf.extpos.send_extpos(*p)
        time.sleep(0.01)


def _estimate(v: VirtualCrazyflie) -> np.ndarray:
    """The estimate as the drone reports it (positioning frame), right now."""
    e = v.estimate()
    return BOARD.pos_to_world(np.array([e[f"stateEstimate.{a}"] for a in "xyz"]))


def _logged(scf: SyncCrazyflie) -> tuple[np.ndarray, float]:
    lc = LogConfig("est", 10)
    for n in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "kalman.varX"):
        lc.add_variable(n)
    with SyncLogger(scf, lc) as logger:
        for _, d, _ in logger:
            return np.array([d[f"stateEstimate.{a}"] for a in "xyz"]), float(d["kalman.varX"])
    raise AssertionError("no log")


def test_mocap_only_the_estimate_follows_the_external_position_and_the_drone_flies(serve) -> None:  # noqa: ANN001
    cfg = load_config("cf21-free", overrides={"sim": {"lighthouse_visible": False}})
    v = VirtualCrazyflie(cfg, start_xy=(0.05, 0.02))  # Lighthouse noise model: it dead-reckons
    srv = serve(v, board=BOARD)
    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        before, var0 = _logged(scf)
        assert np.linalg.norm(before - _world_truth(v)) > 0.05 and var0 > 1.0  # lost
        _stream(cf, v, 0.6)
        np.testing.assert_allclose(_estimate(v), _world_truth(v) + OFFSET, atol=0.006)
        est, var = _logged(scf)  # what cflib logs, a little later: dead-reckoned since
        np.testing.assert_allclose(est, _world_truth(v) + OFFSET, atol=0.01)
        assert var < 1e-4  # the filter's variance with 1 cm measurements at 100 Hz
        # fly on it: take off and hold 0.2 m above the board while the mocap streams
        cf.high_level_commander.takeoff(BOARD.pos_to_world([0, 0, 0.2])[2], 1.5)
        _stream(cf, v, 2.5)
        np.testing.assert_allclose(_estimate(v), _world_truth(v) + OFFSET, atol=0.006)
        assert srv.airborne() and 0.1 < v.true_state()[2] < 0.2 + 0.03  # on its way to 0.2
        cf.high_level_commander.land(BOARD.origin_m[2], 1.0)  # where the mocap says
        _stream(cf, v, 1.3)
    assert srv.localization.received > 200 and not v.crashed


def test_with_the_lighthouse_the_default_sd_barely_moves_it_a_small_one_does(serve) -> None:  # noqa: ANN001
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none")
    srv = serve(v, board=BOARD)
    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        _stream(cf, v, 0.5, pose=True)
        shift = _estimate(v) - _world_truth(v)
        assert np.linalg.norm(shift) < 0.002  # 1 mm Lighthouse against 1 cm: ~1 % of the offset
        cf.param.set_value("locSrv.extPosStdDev", 1e-3)  # as good as the Lighthouse: halfway
        time.sleep(0.2)
        _stream(cf, v, 0.5)
        share = np.dot(_estimate(v) - _world_truth(v), OFFSET) / np.dot(OFFSET, OFFSET)
        assert 0.25 < share < 0.75
        # packed positions: only the item with the drone's id (the radio address' last byte)
        p = _world_truth(v) * 1000
        items = struct.pack("<Bhhh", MY_ID ^ 1, 0, 0, 0) + struct.pack("<Bhhh", MY_ID, *(int(a) for a in p))
        n = srv.localization.received
        for _ in range(30):
            pk = CRTPPacket()
            pk.set_header(CRTPPort.LOCALIZATION, 2)
            pk.data = items
            cf.send_packet(pk)
            time.sleep(0.01)
        q = compress_quat(np.array([0.0, 0.0, 0.0, 1.0]))
        pk = CRTPPacket()
        pk.set_header(CRTPPort.LOCALIZATION, 1)
        pk.data = struct.pack("<BBhhhI", 9, MY_ID, *(int(a) for a in p), q)
        cf.send_packet(pk)
        time.sleep(0.02)
        assert srv.localization.received - n == 31
        np.testing.assert_allclose(_estimate(v), _world_truth(v), atol=0.002)  # mm, quantised


def test_ext_pos_and_loc_srv_log_what_was_received(serve) -> None:  # noqa: ANN001
    """``ext_pos.X/Y/Z`` and ``locSrv.*`` log the last measurement as received (positioning
    frame); zero before the first, as the firmware's statics."""
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none")
    srv = serve(v, board=BOARD)
    names = ("ext_pos.X", "ext_pos.Y", "ext_pos.Z", "locSrv.x", "locSrv.qz", "locSrv.qw")

    def logged() -> dict[str, float]:
        lc = LogConfig("loc", 10)
        for n in names:
            lc.add_variable(n)
        with SyncLogger(scf, lc) as logger:
            for _, d, _ in logger:
                return d
        raise AssertionError("no log")

    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        assert all(val == 0.0 for val in logged().values())
        scf.cf.extpos.send_extpos(0.31, -0.12, 0.07)
        assert srv.wait_for(lambda: srv.localization.received == 1, 2.0)
        d = logged()
        assert (d["ext_pos.X"], d["ext_pos.Y"], d["ext_pos.Z"]) == pytest.approx((0.31, -0.12, 0.07))
        assert d["locSrv.x"] == pytest.approx(0.31) and d["locSrv.qw"] == 0.0  # no pose yet
        scf.cf.extpos.send_extpose(0.32, -0.12, 0.07, 0.0, 0.0, 0.6, 0.8)
        assert srv.wait_for(lambda: srv.localization.received == 2, 2.0)
        d = logged()
        assert d["locSrv.x"] == pytest.approx(0.32) and d["ext_pos.X"] == pytest.approx(0.31)
        assert (d["locSrv.qz"], d["locSrv.qw"]) == pytest.approx((0.6, 0.8))
