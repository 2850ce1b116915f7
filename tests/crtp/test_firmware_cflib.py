"""Stock cflib against the virtual Crazyflie as the 2026 firmware behaves: protocol 12, the
supervisor (bits, arming, emergency stop, reboot), the parameter table (types, persistence),
take-off yaw, and the radio's downlink budget."""

from __future__ import annotations

import errno
import math
import threading
import time
from typing import Any

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
from cflib.utils.power_switch import PowerSwitch
from standin import KinematicStandIn

from magnasketch.board import BoardPose
from magnasketch.config import load_config
from magnasketch.firmware import supervisor as SV
from magnasketch.firmware.mellinger import MASS
from magnasketch.sim.vehicle import VirtualCrazyflie


@pytest.fixture(scope="module", autouse=True)
def _drivers() -> None:
    import cflib.crtp

    cflib.crtp.init_drivers()


def _connect(uri: str) -> SyncCrazyflie:
    return SyncCrazyflie(uri, cf=Crazyflie(rw_cache=None))


def _vehicle(**sim: object) -> VirtualCrazyflie:
    return VirtualCrazyflie(load_config("cf21-free", overrides={"sim": sim}), noise="none")


def _call(fn: Any, *args: Any) -> Any:
    """Call a cflib function that answers through a callback ``(name, value)``; the value."""
    got: list[Any] = []
    done = threading.Event()
    fn(*args, lambda _name, value: (got.append(value), done.set()))
    assert done.wait(2.0), f"no answer to {fn.__name__}"
    return got[0]


def test_supervisor_bits_and_required_arming(serve) -> None:  # noqa: ANN001
    v = _vehicle(motors_require_arming=True)
    srv = serve(v)
    with _connect(srv.uri) as scf:
        cf = scf.cf
        assert cf.platform.get_protocol_version() == 12
        replies: list[bytes] = []
        cf.add_port_callback(CRTPPort.SETPOINT_HL, lambda pk: replies.append(bytes(pk.data)))
        sup = cf.supervisor
        assert sup.read_bitfield() == v.supervisor_info() == SV.CAN_BE_ARMED
        assert sup.can_be_armed and not sup.is_armed and not sup.can_fly
        cf.high_level_commander.takeoff(0.2, 1.0)
        time.sleep(1.2)
        assert float(v.true_state()[2]) == pytest.approx(v.floor_z) and not srv.airborne()
        assert replies and replies[-1][0] == 7 and replies[-1][3] == errno.EBUSY  # refused
        sup.send_arming_request(True)
        assert srv.wait_for(lambda: v.supervisor.armed, 1.0)
        time.sleep(0.15)  # past the bitfield cache
        assert sup.is_armed and sup.can_fly and not sup.can_be_armed
        cf.high_level_commander.takeoff(0.2, 1.0)
        assert srv.wait_for(srv.airborne, 2.0)
        assert replies[-1][3] == 0
        time.sleep(0.5)
        assert sup.is_flying and sup.hl_control_active
        assert sup.read_bitfield() & 0xFF == v.supervisor_info() & 0xFF
        cf.high_level_commander.land(0.0, 1.0)
        time.sleep(1.3)
        cf.high_level_commander.stop()
    kinds = srv.record.kinds()
    assert kinds[:3] == ["hl_takeoff", "arm", "hl_takeoff"] and not v.crashed


def test_emergency_stop_locks_and_a_reboot_unlocks(serve) -> None:  # noqa: ANN001
    v = _vehicle()
    srv = serve(v)
    with _connect(srv.uri) as scf:
        cf, sup = scf.cf, scf.cf.supervisor
        assert sup.is_auto_armed and sup.is_armed and sup.can_fly
        cf.high_level_commander.takeoff(0.1, 0.5)
        assert srv.wait_for(srv.airborne, 2.0)
        sup.send_emergency_stop()
        assert srv.wait_for(lambda: not v.motors().any(), 1.0)
        time.sleep(0.15)
        assert sup.is_locked and not sup.can_fly
        cf.high_level_commander.takeoff(0.1, 0.5)  # ignored
        time.sleep(0.5)
        assert not v.motors().any()
    ps = PowerSwitch(srv.uri)  # what cflib's reboot sends: bootloader reset, over the link
    ps.reboot_to_fw()
    ps.close()
    assert srv.wait_for(lambda: not v.supervisor.locked, 1.0) and v.status == "ok"
    with _connect(srv.uri) as scf:
        assert scf.cf.supervisor.can_fly and not scf.cf.supervisor.is_locked
        # the arming request of firmware older than protocol 12: platform port, channel 0
        pk = CRTPPacket()
        pk.set_header(CRTPPort.PLATFORM, 0)
        pk.data = bytes([1, 0])  # disarm
        scf.cf.send_packet(pk)
        # cflib's radio thread sends it: a loaded machine may take a while (returns at once)
        assert srv.wait_for(lambda: not v.supervisor.armed, 3.0)
    assert "emergency_stop" in srv.record.kinds() and "reboot" in srv.record.kinds()


def test_parameter_table_types_persistence_and_the_controller(serve) -> None:  # noqa: ANN001
    v = VirtualCrazyflie(load_config("cf21-free"), noise="none", controller="mellinger")
    srv = serve(v)
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        p = scf.cf.param
        el = p.toc.get_element_by_complete_name
        assert float(p.get_value("ctrlMel.mass")) == pytest.approx(0.029)  # firmware CF_MASS
        for name in ("ctrlMel.mass", "ctrlMel.massThrust", "ctrlMel.kd_omega_rp",
                     "ctrlMel.i_range_m_z", "posCtlPid.zKi"):  # fmt: skip
            assert el(name).ctype == "float" and el(name).is_persistent(), name
        assert el("posCtlPid.thrustBase").ctype == "uint16_t"
        assert el("stabilizer.controller").ctype == "uint8_t"
        assert not el("stabilizer.controller").is_persistent()
        assert float(p.get_value("posCtlPid.thrustBase")) == v.cfg.sim.thrust_base_pwm
        state = _call(p.persistent_get_state, "ctrlMel.mass")
        assert not state.is_stored and state.default_value == pytest.approx(0.029)
        p.set_value("ctrlMel.mass", 0.0339)
        assert srv.wait_for(lambda: v.mel_gains[MASS] == pytest.approx(0.0339), 1.0)
        assert _call(p.persistent_store, "ctrlMel.mass") is True
        state = _call(p.persistent_get_state, "ctrlMel.mass")
        assert state.is_stored and state.stored_value == pytest.approx(0.0339)
        assert _call(p.get_default_value, "ctrlMel.mass") == pytest.approx(0.029)
        p.set_value("ctrlMel.kp_z", 2.5)
        assert srv.wait_for(lambda: v.get_param("ctrlMel.kp_z") == 2.5, 1.0)
    srv.reboot()  # defaults, then what was stored
    assert v.get_param("ctrlMel.mass") == pytest.approx(0.0339)
    assert v.get_param("ctrlMel.kp_z") == pytest.approx(v.cfg.sim.mel_pos_z[0])
    with _connect(srv.uri) as scf:
        scf.wait_for_params()
        assert float(scf.cf.param.get_value("ctrlMel.mass")) == pytest.approx(0.0339)
        assert _call(scf.cf.param.persistent_clear, "ctrlMel.mass") is True
        assert not _call(scf.cf.param.persistent_get_state, "ctrlMel.mass").is_stored


@pytest.mark.parametrize(("yaw", "board_yaw_deg"), [(0.0, -30.0), (None, 0.0)])
def test_takeoff_yaw_in_the_world_frame(serve, yaw, board_yaw_deg) -> None:  # noqa: ANN001
    """The board is yawed 30 deg: a drone standing square on it faces 30 deg in the world."""
    v = _vehicle()
    srv = serve(v, board=BoardPose((0.0, 0.0, 0.0), math.radians(30)))
    with _connect(srv.uri) as scf:
        scf.cf.high_level_commander.takeoff(0.15, 1.0, yaw=yaw)
        time.sleep(2.0)
        assert v.euler_deg()[2] == pytest.approx(board_yaw_deg, abs=1.5)
        scf.cf.high_level_commander.land(0.0, 1.0, yaw=None)
        time.sleep(1.3)
        scf.cf.high_level_commander.stop()


def _stream_blocks(srv, n_blocks: int, seconds: float) -> dict[int, list[int]]:  # noqa: ANN001
    """Start ``n_blocks`` 10 ms log blocks for ``seconds``; their timestamps (ms) as received."""
    names = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "pm.vbat", "supervisor.info"]
    stamps: dict[int, list[int]] = {i: [] for i in range(n_blocks)}
    with _connect(srv.uri) as scf:
        confs = []
        for i in range(n_blocks):
            lc = LogConfig(f"b{i}", period_in_ms=10)
            for n in names:
                lc.add_variable(n)
            scf.cf.log.add_config(lc)
            lc.data_received_cb.add_callback(lambda ts, _d, _lc, i=i: stamps[i].append(ts))
            confs.append(lc)
        for lc in confs:
            lc.start()
        time.sleep(seconds)
        for lc in confs:
            lc.stop()
        srv.wait_for(lambda: len(srv.downlink) == 0, 2.0)
        time.sleep(0.1)
    return stamps


def test_log_blocks_beyond_the_downlink_budget_are_dropped_and_counted(serve) -> None:  # noqa: ANN001
    srv = serve(KinematicStandIn(load_config(), noise="none"))  # 500 packets/s, 200 queued
    stamps = _stream_blocks(srv, 6, 3.5)  # 600 packets/s: the queue fills after 2 s
    got = sum(len(s) for s in stamps.values())
    assert srv.log_dropped > 50
    assert got == srv.log.sent - srv.log_dropped  # every packet that was queued arrived
    # the client sees the drops as gaps in the firmware timestamps: 10 ms periods missing, in
    # the middle of a block or at its end (the blocks last in the queue starve)
    assert any(np.max(np.diff(s)) >= 20 for s in stamps.values())
    t_end = max(s[-1] for s in stamps.values())
    missing = sum(round((t_end - s[0]) / 10) + 1 - len(s) for s in stamps.values())
    assert missing == pytest.approx(srv.log_dropped, rel=0.2)

    srv2 = serve(KinematicStandIn(load_config(), noise="none"))
    stamps = _stream_blocks(srv2, 3, 3.5)  # 300 packets/s: fits
    assert srv2.log_dropped == 0
    assert sum(len(s) for s in stamps.values()) == srv2.log.sent
    assert all(np.median(np.diff(s)) == pytest.approx(10, abs=1) for s in stamps.values())
