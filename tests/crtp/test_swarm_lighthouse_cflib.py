"""What the Bitcraze examples of a Lighthouse-deck Crazyflie use, through stock cflib, not
covered elsewhere: ``Swarm`` with one drone (estimator reset, estimated positions, a parallel
flight), the Lighthouse status log variables when the base stations go out of view, and the
localization port's emergency stop and the emergency-stop watchdog, each until a reboot over
the link (``PowerSwitch``). Waits are on state with generous timeouts."""

from __future__ import annotations

import struct
import time

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.swarm import CachedCfFactory, Swarm
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crazyflie.syncLogger import SyncLogger
from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
from cflib.utils.power_switch import PowerSwitch

from magnasketch.config import load_config
from magnasketch.firmware import supervisor as SV
from magnasketch.sim.vehicle import VirtualCrazyflie


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _sim_wait(v: VirtualCrazyflie, seconds: float) -> None:
    """Wait ``seconds`` of simulated time (the simulation may run behind the wall clock)."""
    t_end, wall_end = v.t + seconds, time.monotonic() + 4 * seconds + 5
    while v.t < t_end:
        assert time.monotonic() < wall_end, "the simulation stopped"
        time.sleep(0.01)


def test_swarm_with_one_drone(serve) -> None:  # noqa: ANN001
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none")
    srv = serve(v)
    flown: list[np.ndarray] = []

    def fly(scf: SyncCrazyflie) -> None:  # what swarm scripts run in parallel_safe
        hl = scf.cf.high_level_commander
        hl.takeoff(0.3, 1.0)
        _sim_wait(v, 1.5)
        hl.go_to(0.15, 0.0, 0.0, 0.0, 1.0, relative=True)
        _sim_wait(v, 1.5)
        flown.append(np.array(v.true_state()[0:3]))
        hl.land(0.0, 1.5)
        _sim_wait(v, 2.0)
        hl.stop()

    with Swarm({srv.uri}, factory=CachedCfFactory(rw_cache=None)) as swarm:
        swarm.reset_estimators()  # kalman.resetEstimation, then the variances settle
        assert srv.record.count("param") >= 2
        pos = swarm.get_estimated_positions()[srv.uri]
        np.testing.assert_allclose([pos.x, pos.y, pos.z], v.true_state()[0:3], atol=0.01)
        swarm.parallel_safe(fly)
    np.testing.assert_allclose(flown[0], [0.15, 0.0, 0.3], atol=0.03)
    assert not srv.airborne() and v.status == "ok"


def test_lighthouse_status_logs_follow_the_base_stations(serve) -> None:  # noqa: ANN001
    cfg = load_config("cf21-free", overrides={"sim": {"lighthouse_lost_after_s": 4.0}})
    v = VirtualCrazyflie(cfg, noise="none")
    srv = serve(v)
    names = ("lighthouse.status", "lighthouse.bsActive", "lighthouse.bsReceive",
             "lighthouse.bsGeoVal", "lighthouse.bsCalVal", "kalman.varX")  # fmt: skip

    def logged() -> dict[str, float]:
        lc = LogConfig("lh", 100)
        for n in names:
            lc.add_variable(n)
        with SyncLogger(scf, lc) as logger:
            for _, d, _ in logger:
                return d
        raise AssertionError("no log")

    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        assert v.t < 3.5, "connecting took too long for this test"
        d = logged()
        assert d["lighthouse.status"] == 2 and d["lighthouse.bsActive"] == 0b11  # estimating
        assert d["lighthouse.bsReceive"] == 0b11 and d["lighthouse.bsGeoVal"] == 0b11
        assert d["lighthouse.bsCalVal"] == 0b11 and d["kalman.varX"] < 1e-4
        _sim_wait(v, 4.5 - v.t)  # the base stations go out of view at 4 s
        d = logged()
        assert d["lighthouse.status"] == 0 and d["lighthouse.bsActive"] == 0
        assert d["lighthouse.bsGeoVal"] == 0b11  # the stored geometry stays valid
        var = d["kalman.varX"]
        _sim_wait(v, 0.5)
        assert logged()["kalman.varX"] > var  # dead reckoning: the variance grows


def _loc_packet(cf: Crazyflie, kind: int) -> None:
    pk = CRTPPacket()
    pk.set_header(CRTPPort.LOCALIZATION, 1)
    pk.data = struct.pack("<B", kind)
    cf.send_packet(pk)


def test_localization_emergency_stop_and_its_watchdog_lock_until_a_reboot(serve) -> None:  # noqa: ANN001
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none")
    srv = serve(v)
    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        cf.high_level_commander.takeoff(0.2, 1.0)
        assert srv.wait_for(lambda: v.true_state()[2] > 0.1, 5.0)
        _loc_packet(cf, 3)  # the localization port's (deprecated) emergency stop
        assert srv.wait_for(lambda: v.supervisor.locked, 2.0)
        assert srv.wait_for(lambda: cf.supervisor.read_bitfield() & SV.IS_LOCKED, 2.0)
        assert srv.wait_for(lambda: not srv.airborne(), 5.0)  # it fell
    PowerSwitch(srv.uri).stm_power_cycle()
    assert srv.wait_for(lambda: not v.supervisor.locked, 3.0)
    with SyncCrazyflie(srv.uri, cf=Crazyflie(rw_cache=None)) as scf:
        cf = scf.cf
        assert not cf.supervisor.read_bitfield() & SV.IS_LOCKED
        _loc_packet(cf, 4)  # the watchdog: armed by its first refresh, 1 s later it stops
        _sim_wait(v, 0.5)
        assert not v.supervisor.locked
        assert srv.wait_for(lambda: v.supervisor.locked, 3.0)
    assert "emergency_stop" in srv.record.kinds()
