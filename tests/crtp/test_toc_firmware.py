"""The firmware's parameter and log tables of contents, through stock cflib over UDP: names,
types, access and defaults of crazyflie-firmware, writes that reach the simulator's models,
persistent storage across a reboot, logging of the simulated values, cflib's examples."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.param import ParamTocElement
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crazyflie.syncLogger import SyncLogger
from standin import KinematicStandIn

from magnasketch.board import BoardPose
from magnasketch.config import load_config
from magnasketch.crtp.firmware_table import log_entries, param_entries
from magnasketch.crtp.toc import LOG_VARS, PARAM_VARS, toc_crc, toc_entry
from magnasketch.firmware import supervisor as SV
from magnasketch.firmware.params import BOOT_VALUES, PARAM_SPECS, default_values
from magnasketch.firmware.pid import (
    K_D,
    K_P,
    PID_PITCH,
    PID_PITCH_RATE,
    PID_ROLL,
    PID_ROLL_RATE,
    gain,
)
from magnasketch.firmware.stabilizer import MODE_MELLINGER, MODE_PID
from magnasketch.sim.vehicle import VirtualCrazyflie


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _connect(uri: str, cache: str | None = None) -> SyncCrazyflie:
    return SyncCrazyflie(uri, cf=Crazyflie(rw_cache=cache))


def _call(fn: Any, *args: Any) -> Any:
    """Call a cflib function that answers through a callback ``(name, value)``; the value."""
    got: list[Any] = []
    done = threading.Event()
    fn(*args, lambda _name, value: (got.append(value), done.set()))
    assert done.wait(2.0), f"no answer to {fn.__name__}"
    return got[0]


def _vehicle(controller: str = "pid") -> VirtualCrazyflie:
    return VirtualCrazyflie(load_config("cf21-free"), noise="none", controller=controller)


def test_the_table_is_the_firmwares() -> None:
    names = {e.name for e in param_entries()}
    for n in ("stabilizer.estimator", "stabilizer.controller", "stabilizer.stop",
              "posCtlPid.zKp", "velCtlPid.vzKi", "pid_attitude.roll_kp", "pid_rate.yaw_kp",
              "ctrlMel.kp_z", "commander.enHighLevel", "hlCommander.vtoff", "hlCommander.vland",
              "kalman.resetEstimation", "kalman.pNAcc_z", "locSrv.extPosStdDev",
              "locSrv.extQuatStdDev", "lighthouse.method", "lighthouse.systemType", "led.bitmask",
              "ring.effect", "deck.bcLighthouse4", "deck.bcFlow2", "motorPowerSet.enable",
              "powerDist.idleThrust", "supervisor.tmblChckEn", "pm.lowVoltage",
              "health.startPropTest", "system.selftestPassed", "cpu.flash"):  # fmt: skip
        assert n in names, n
    logs = {e.name for e in log_entries()}
    for n in ("stateEstimate.qw", "stateEstimateZ.quat", "kalman.stateX", "kalman.varPZ",
              "ctrltarget.x", "controller.cmd_thrust", "motor.m1", "stabilizer.thrust", "acc.z",
              "gyro.x", "range.zrange", "lighthouse.bsActive", "pm.vbat", "pm.state",
              "pm.batteryLevel", "supervisor.info", "sys.isFlying", "health.motorPass",
              "posCtl.targetVZ", "ctrlMel.cmd_thrust", "baro.asl", "radio.rssi"):  # fmt: skip
        assert n in logs, n
    spec = {p.name: p for p in PARAM_SPECS}
    # types, flags and defaults as declared in crazyflie-firmware 2026.08
    assert (spec["posCtlPid.zKp"].ctype, spec["posCtlPid.zKp"].persistent) == ("float", True)
    assert spec["posCtlPid.zKp"].default == 2.0 and spec["posCtlPid.zKi"].default == 0.5
    assert spec["pid_rate.yaw_ki"].default == pytest.approx(16.7)
    assert spec["posCtlPid.thrustBase"].default == 36000 and spec["ctrlMel.mass"].default == (
        pytest.approx(0.029))  # fmt: skip
    assert spec["pid_attitude.attFiltEn"].ctype == "int8"
    assert spec["deck.bcLighthouse4"].readonly and spec["deck.bcLighthouse4"].core
    assert not spec["kalman.resetEstimation"].persistent and spec["ring.effect"].default == 6
    assert spec["hlCommander.vtoff"].default == 0.5 and spec["commander.enHighLevel"].default == 0
    # the simulator's default config is the stock firmware: only what a boot detects differs
    d = default_values(load_config().sim, 0, 0.034, 128000.0)
    differ = {p.name for p in PARAM_SPECS if abs(d[p.name] - p.default) > 1e-6 * max(1, p.default)}
    assert differ == set(BOOT_VALUES) - {n for n, v in BOOT_VALUES.items() if v == spec[n].default}
    # every TOC item fits a CRTP packet; the CRC follows the table (cflib caches by it)
    assert len({n for n, _ in LOG_VARS}) == len(LOG_VARS) > 300
    assert len({p.name for p in PARAM_VARS}) == len(PARAM_VARS) > 200
    items = [toc_entry(p.name, p.type_byte) for p in PARAM_VARS]
    assert max(3 + len(e) for e in items) <= 30
    assert toc_crc(items) != toc_crc([*items[:-1], toc_entry("sim.virtual", 0x08)])


def test_parameters_read_write_and_reach_the_models(serve) -> None:  # noqa: ANN001
    v = _vehicle()
    srv = serve(v)
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        p = scf.cf.param
        el = p.toc.get_element_by_complete_name
        assert float(p.get_value("posCtlPid.zKp")) == 2.0
        assert float(p.get_value("pid_attitude.roll_kp")) == 6.0
        assert p.get_value("stabilizer.controller") == "1"
        assert p.get_value("stabilizer.estimator") == "2"  # the Lighthouse deck wants Kalman
        assert p.get_value("deck.bcLighthouse4") == "1" and p.get_value("deck.bcLoco") == "0"
        assert el("deck.bcLighthouse4").access == ParamTocElement.RO_ACCESS
        assert el("pid_rate.roll_kd").is_persistent() and el("led.bitmask").ctype == "uint8_t"
        assert _call(p.get_default_value, "velCtlPid.vzKi") == pytest.approx(15.0)
        writes = {"posCtlPid.zKp": 2.5, "velCtlPid.vzKp": 20.0, "pid_attitude.roll_kp": 7.0,
                  "pid_rate.pitch_kd": 3.0,
                  "posCtlPid.thrustBase": 38000, "hlCommander.vland": 0.3, "led.bitmask": 5,
                  "locSrv.extPosStdDev": 0.02, "kalman.pNAcc_z": 0.8}  # fmt: skip
        for name, value in writes.items():
            p.set_value(name, value)
        for name, value in writes.items():  # the write's answer: the value the drone holds
            assert srv.wait_for(lambda n=name, x=value: float(p.get_value(n)) == pytest.approx(x),
                                2.0), name  # fmt: skip
        assert v.poscon.pz.kp == 2.5 and v.poscon.vz.kp == 20.0
        assert v.poscon.thrust_base == 38000
        # roll and pitch are PIDs of their own: a roll gain leaves pitch alone, and the other way
        assert v.att_gains[gain(PID_ROLL, K_P)] == 7.0 and v.att_gains[gain(PID_PITCH, K_P)] == 6.0
        assert v.att_gains[gain(PID_PITCH_RATE, K_D)] == 3.0
        assert v.att_gains[gain(PID_ROLL_RATE, K_D)] == 2.5
        assert v.high_level.landing_velocity == pytest.approx(0.3)  # hlCommander.vland
        with pytest.raises(AttributeError):  # cflib knows it is read-only...
            p.set_value("deck.bcLighthouse4", 0)
        p.set_value_raw("deck.bcLighthouse4", 0x08, 0)  # ...and so does the drone
        p.set_value("stabilizer.controller", 3)  # INDI: not simulated, refused
        time.sleep(0.2)
        assert v.get_param("deck.bcLighthouse4") == 1 and v.controller == "pid"


def test_switching_the_controller_takes_effect_in_flight(serve) -> None:  # noqa: ANN001
    v = _vehicle()
    srv = serve(v)
    with _connect(srv.uri) as scf:
        cf = scf.cf
        cf.param.set_value("stabilizer.controller", 2)
        assert srv.wait_for(lambda: v.controller == "mellinger", 2.0)
        cf.high_level_commander.takeoff(0.2, 0.8)
        assert srv.wait_for(lambda: v.mode == MODE_MELLINGER and srv.airborne(), 3.0)
        lc = LogConfig("ctl", 10)
        for n in ("ctrlMel.cmd_thrust", "controller.cmd_thrust", "stabilizer.thrust"):
            lc.add_variable(n)
        with SyncLogger(scf, lc) as logger:
            mel = next(iter(logger))[1]
        cf.param.set_value("stabilizer.controller", 1)
        assert srv.wait_for(lambda: v.mode == MODE_PID, 2.0)
        with SyncLogger(scf, lc) as logger:
            pid = next(iter(logger))[1]
        cf.high_level_commander.land(0.0, 0.8)
        assert srv.wait_for(lambda: not srv.airborne(), 3.0)
        cf.high_level_commander.stop()
    assert mel["ctrlMel.cmd_thrust"] > 20000 and mel["controller.cmd_thrust"] == 0
    assert mel["stabilizer.thrust"] == pytest.approx(mel["ctrlMel.cmd_thrust"], rel=1e-3)
    assert pid["controller.cmd_thrust"] > 20000 and not v.crashed


def test_persistent_parameters_survive_a_reboot(serve) -> None:  # noqa: ANN001
    v = KinematicStandIn(load_config(), noise="none")
    srv = serve(v)
    names = ("posCtlPid.zKp", "pid_rate.roll_kp", "ring.effect")
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        p = scf.cf.param
        for n, x in zip(names, (2.5, 200.0, 3), strict=True):
            p.set_value(n, x)
            assert srv.wait_for(lambda n=n, x=x: v.get_param(n) == x, 2.0)
            assert _call(p.persistent_store, n) is True
        state = _call(p.persistent_get_state, "pid_rate.roll_kp")
        assert state.is_stored and state.stored_value == 200.0 and state.default_value == 250.0
        assert not _call(p.persistent_get_state, "pid_rate.pitch_kp").is_stored
        p.set_value("pid_attitude.yaw_kp", 5.0)  # written, not stored
        assert srv.wait_for(lambda: v.get_param("pid_attitude.yaw_kp") == 5.0, 2.0)
    srv.reboot()
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        p = scf.cf.param
        assert [float(p.get_value(n)) for n in names] == [2.5, 200.0, 3.0]
        assert float(p.get_value("pid_attitude.yaw_kp")) == 6.0
        assert _call(p.persistent_clear, "posCtlPid.zKp") is True
        assert not _call(p.persistent_get_state, "posCtlPid.zKp").is_stored
    srv.reboot()
    assert v.get_param("posCtlPid.zKp") == 2.0 and v.get_param("pid_rate.roll_kp") == 200.0


def test_logging_sync_and_async_carries_the_simulated_values(serve) -> None:  # noqa: ANN001
    board = BoardPose((0.5, -0.2, 0.1), 0.0)
    v = _vehicle()
    srv = serve(v, board=board)
    with _connect(srv.uri) as scf:
        cf = scf.cf
        cf.high_level_commander.takeoff(0.35, 0.8)  # world frame: 0.25 above the board
        assert srv.wait_for(lambda: srv.airborne() and v.true_state()[2] > 0.2, 3.0)
        est = LogConfig("est", 10)
        for n in ("stateEstimate.x", "stateEstimate.z", "kalman.stateX", "kalman.stateZ",
                  "pm.vbat", "pm.state"):  # fmt: skip
            est.add_variable(n)
        with SyncLogger(scf, est) as logger:
            rows = [d for _, (_, d, _) in zip(range(10), logger, strict=False)]
        true = board.pos_to_world(v.true_state()[0:3])
        got: list[dict[str, float]] = []
        done = threading.Event()
        sup = LogConfig("sup", 20)
        for n in ("supervisor.info", "motor.m1", "ctrltarget.x", "ctrltarget.z",
                  "stateEstimate.qw", "kalman.varPX", "sys.isFlying"):  # fmt: skip
            sup.add_variable(n)
        cf.log.add_config(sup)
        sup.data_received_cb.add_callback(
            lambda _ts, data, _lc: (got.append(data), len(got) >= 5 and done.set()))
        sup.start()
        assert done.wait(3.0)
        sup.stop()
        cf.high_level_commander.land(0.0, 0.8)
        assert srv.wait_for(lambda: not srv.airborne(), 3.0)
        cf.high_level_commander.stop()
    r, s = rows[-1], got[-1]
    assert r["stateEstimate.x"] == pytest.approx(0.5, abs=0.02)  # world frame: board origin
    assert r["kalman.stateX"] == r["stateEstimate.x"] and r["kalman.stateZ"] == r["stateEstimate.z"]
    assert 0.3 < r["stateEstimate.z"] < 0.4
    assert r["stateEstimate.z"] == pytest.approx(true[2], abs=0.01)  # noise "none": the truth
    assert 3.5 < r["pm.vbat"] < 4.2 and r["pm.state"] == 0  # on battery, not low
    assert s["supervisor.info"] & SV.CAN_FLY and s["supervisor.info"] & SV.IS_FLYING
    assert s["sys.isFlying"] == 1 and 20000 < s["motor.m1"] < 65535
    assert s["ctrltarget.x"] == pytest.approx(0.5, abs=0.01)
    assert s["ctrltarget.z"] == pytest.approx(0.35, abs=0.01)
    assert abs(s["stateEstimate.qw"]) > 0.99 and 0 < s["kalman.varPX"] < 1e-2


def test_cflib_basicparam_and_basiclog_examples(serve, tmp_path) -> None:  # noqa: ANN001
    """What cflib's examples/parameters/basicparam.py and examples/logging/basiclog.py do:
    every parameter by group callback, cpu.flash, pid_attitude.pitch_kd written and read back;
    a stabilizer log block with pm.vbat as FP16. Twice, the second time from the TOC cache."""
    srv = serve(KinematicStandIn(load_config(), noise="none"))
    for _ in range(2):
        _examples(srv.uri, str(tmp_path / "cache"))


def _examples(uri: str, cache: str) -> None:
    cf = Crazyflie(rw_cache=cache)
    all_read, readback, logged = threading.Event(), threading.Event(), threading.Event()
    values: dict[str, str] = {}
    pending: set[str] = set()
    rows: list[dict[str, float]] = []

    def on_param(name: str, value: str) -> None:
        values[name] = value
        pending.discard(name)
        if not pending:
            all_read.set()

    def on_connected(_uri: str) -> None:  # as the example: a callback for every group
        toc = cf.param.toc.toc
        pending.update(f"{g}.{n}" for g in toc for n in toc[g])
        for group in sorted(toc):
            cf.param.add_update_callback(group=group, name=None, cb=on_param)

    def on_kd(_name: str, value: str) -> None:
        values["kd"] = value
        readback.set()

    cf.connected.add_callback(on_connected)
    cf.open_link(uri)
    try:
        assert all_read.wait(5.0)
        assert int(values["cpu.flash"]) == 1024 and len(values) > 200
        for group in cf.param.toc.toc:
            cf.param.remove_update_callback(group=group, cb=on_param)
        cf.param.add_update_callback(group="pid_attitude", name="pitch_kd", cb=on_kd)
        cf.param.set_value("pid_attitude.pitch_kd", "0.42")
        assert readback.wait(2.0) and float(values["kd"]) == pytest.approx(0.42)
        lg = LogConfig(name="Stabilizer", period_in_ms=100)
        for n in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stabilizer.roll",
                  "stabilizer.pitch", "stabilizer.yaw"):  # fmt: skip
            lg.add_variable(n, "float")
        lg.add_variable("pm.vbat", "FP16")
        cf.log.add_config(lg)
        lg.data_received_cb.add_callback(lambda _ts, data, _lc: (rows.append(data), logged.set()))
        lg.start()
        assert logged.wait(2.0)
        assert rows[0]["pm.vbat"] == pytest.approx(4.1, abs=0.01)  # FP16: 3 digits
        assert np.isfinite(list(rows[0].values())).all()
    finally:
        cf.close_link()
