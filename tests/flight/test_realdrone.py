"""What a real drone does that the simulator used to hide (the review against the firmware):
position fix, arming, controller parameters, hand-over, rounding, a stylus that will not lift.
Each flies the sequence in-process against the virtual Crazyflie behaving as the firmware does."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import fast_config, figure8
from helpers import phases as _modes

from magnasketch.config import override
from magnasketch.errors import UserError
from magnasketch.flight.rounding import cflib_values
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flight.simbackend import SimBackend
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.sim.vehicle import VirtualCrazyflie


class Spy(SimBackend):
    """SimBackend recording notify-stops, high-level commands and parameter writes."""

    def __init__(self, vehicle, **kw) -> None:  # noqa: ANN001
        super().__init__(vehicle, **kw)
        self.notify: list[int] = []
        self.hl: list[str] = []
        self.writes: list[tuple[str, float]] = []

    def notify_setpoint_stop(self, ms: int) -> None:
        self.notify.append(ms)
        super().notify_setpoint_stop(ms)

    def hl_land(self, z: float, d: float) -> None:
        self.hl.append("land")
        super().hl_land(z, d)

    def hl_stop(self) -> None:
        self.hl.append("stop")
        super().hl_stop()

    def set_param(self, name: str, value: float) -> None:
        self.writes.append((name, float(value)))
        super().set_param(name, value)


def _cfg(controller: str = "mellinger", **sim: object):  # noqa: ANN202
    cfg = fast_config(controller=controller)
    return override(cfg, {"sim": dict(sim)}, "test") if sim else cfg


def _fly(tmp_path, cfg, traj=None, backend=None):  # noqa: ANN001, ANN202
    v = VirtualCrazyflie(cfg, seed=0, controller="pid", start_xy=(-0.1, -0.05))
    b = backend(v) if backend else Spy(v)
    seq = FlightSequence(b, traj or figure8(), cfg, tmp_path / "log.csv")
    return seq, b, v


def test_a_normal_flight_streams_every_phase_and_restores_what_it_set(tmp_path) -> None:  # noqa: ANN001
    seq, b, v = _fly(tmp_path, _cfg())
    r = seq.run()
    assert r.status == "landed" and v.status == "ok", (r.reason, v.status)
    log = read_flight_log(tmp_path / "log.csv")
    assert _modes(log) == ["idle", "takeoff", "goto", "descend", "hold", "draw", "lift", "goto",
                           "land", "landed"]  # fmt: skip
    assert b.hl == ["land", "stop"]  # no high-level take-off or move: the watchdog guards them
    assert b.notify == [0]  # one notify-stop, for the landing, remain-valid 0 (pre-2022 firmware)
    # the Mellinger mass was written for the flight and put back after it
    assert ("ctrlMel.mass", pytest.approx(fast_config().model.mass_kg)) in b.writes
    assert v.get_param("ctrlMel.mass") == pytest.approx(0.029)
    assert v.get_param("stabilizer.controller") == 1.0
    assert any("restored" in e for _, e in r.events)


def test_no_base_station_in_view_refuses_to_take_off(tmp_path) -> None:  # noqa: ANN001
    cfg = override(_cfg(lighthouse_visible=False), {"flight": {"estimator_timeout_s": 3.0}}, "t")
    seq, b, v = _fly(tmp_path, cfg)
    z0 = float(v.true_state()[2])
    with pytest.raises(UserError, match="base station"):
        seq.run()
    assert float(v.true_state()[2]) == pytest.approx(z0, abs=1e-4)  # never left the floor
    assert not v.motors().any()
    # the trap the old check fell into: the velocity variances were small all along
    assert v.estimate()["kalman.varPX"] < 1e-3 < v.estimate()["kalman.varX"]


def test_base_stations_lost_in_flight_lift_and_land(tmp_path) -> None:  # noqa: ANN001
    seq, b, v = _fly(tmp_path, _cfg(lighthouse_lost_after_s=5.0))
    r = seq.run()
    assert r.status == "aborted" and "position fix lost" in r.reason, r.reason
    assert "crashed" not in v.status and not v.motors().any()
    log = read_flight_log(tmp_path / "log.csv")
    assert "abort" in _modes(log) and _modes(log)[-1] == "landed"


def test_a_drone_that_requires_arming_is_armed_then_disarmed(tmp_path) -> None:  # noqa: ANN001
    seq, b, v = _fly(tmp_path, _cfg(motors_require_arming=True))
    r = seq.run()
    assert r.status == "landed", r.reason
    log = read_flight_log(tmp_path / "log.csv")
    assert np.nanmax(log.col("true_z")) > 0.1  # it really flew
    assert any(e == "armed" for _, e in r.events) and any(e == "disarmed" for _, e in r.events)
    assert not v.supervisor_info() & 0b10  # disarmed again


class NoSupervisor(Spy):
    """Firmware that reports no supervisor state (so nothing tells the flight to arm)."""

    def supervisor_info(self) -> None:
        return None


def test_a_drone_that_stays_on_the_ground_is_not_reported_as_flown(tmp_path) -> None:  # noqa: ANN001
    seq, b, v = _fly(tmp_path, _cfg(motors_require_arming=True), backend=NoSupervisor)
    r = seq.run()
    assert r.status == "aborted" and "did not leave the ground" in r.reason
    assert not r.took_off
    log = read_flight_log(tmp_path / "log.csv")
    assert "draw" not in _modes(log)


def test_the_mellinger_mass_the_flight_writes_keeps_the_hover_on_height(tmp_path) -> None:  # noqa: ANN001
    """The firmware's default ctrlMel.mass is a bare Crazyflie's: left as it is (as the flight
    did before it wrote the mass), the stylus-laden drone sags centimetres below its moves."""
    sag = {}
    for mass in (0.0, 0.029):  # 0: the model's mass (the default); 0.029: the firmware default
        cfg = override(_cfg(), {"flight": {"mellinger_mass_kg": mass}}, "t")
        seq, b, v = _fly(tmp_path, cfg)
        assert seq.run().status == "landed"
        log = read_flight_log(tmp_path / "log.csv")
        moving = log.col("mode") == MODES.index("goto")
        sag[mass] = float(np.nanmedian(log.col("sp_z")[moving] - log.col("true_z")[moving]))
    assert sag[0.029] > 0.02  # the unwritten default
    assert abs(sag[0.0]) < 0.4 * sag[0.029]


def test_gains_that_differ_from_the_simulators_are_warned_about(tmp_path) -> None:  # noqa: ANN001
    seq, b, v = _fly(tmp_path, _cfg())
    v.set_param("ctrlMel.kp_z", 0.55)  # a user stored their own tuning on the drone
    r = seq.run()
    assert any("ctrlMel.kp_z is 0.55" in e for _, e in r.events)


def test_the_mellinger_gains_the_flight_writes_are_read_back_and_restored(tmp_path) -> None:  # noqa: ANN001
    cfg = override(_cfg(), {"flight": {"mellinger_xy_gains": [2.0, 0.45, 1.0, 0.02],
                                       "mellinger_att_gains": [140000.0, 20000.0]}}, "t")
    seq, b, v = _fly(tmp_path, cfg)
    v.set_param("ctrlMel.kp_xy", 0.55)  # what the drone held: the flight writes its own over it
    r = seq.run()
    assert r.status == "landed", r.reason
    written = dict(b.writes)
    assert written["ctrlMel.kp_xy"] == pytest.approx(0.55)  # the last write to it: the restore
    for name, want in zip(("kp_xy", "kd_xy", "ki_xy", "i_range_xy", "kR_xy", "kw_xy"),
                          (*cfg.flight.mellinger_xy_gains, *cfg.flight.mellinger_att_gains),
                          strict=True):  # fmt: skip
        assert f"ctrlMel.{name}" in written
        assert (f"ctrlMel.{name}", pytest.approx(want)) in b.writes
    assert v.get_param("ctrlMel.kp_xy") == pytest.approx(0.55)  # put back
    assert v.get_param("ctrlMel.kR_xy") == pytest.approx(cfg.sim.mel_att_xy[0])
    assert not any("ctrlMel.kp_xy is" in e for _, e in r.events)  # written, so not warned about


class StuckOnTheBoard(Spy):
    """The estimate never rises off the board while lifting (the magnet holds the stylus)."""

    def telemetry(self):  # noqa: ANN201
        tel = super().telemetry()
        if self.stuck:
            tel.pos[2] = min(tel.pos[2], 0.0)
        return tel

    stuck = False


def test_still_on_the_board_after_the_lift_lands_in_place(tmp_path) -> None:  # noqa: ANN001
    # no attitude estimate error: it holds the estimate millimetres off the streamed setpoint,
    # and the logged setpoints after the lift (holds, the high-level landing) start from there
    cfg = override(_cfg(attitude_error_deg=0.0), {"flight": {"lift_timeout_s": 0.5}}, "t")
    seq, b, v = _fly(tmp_path, cfg, backend=StuckOnTheBoard)
    orig = seq._lift

    def lift(mode: str) -> None:
        b.stuck = True
        orig(mode)
        b.stuck = False

    seq._lift = lift  # type: ignore[method-assign]
    r = seq.run()
    assert any("landing in place" in e for _, e in r.events)
    log = read_flight_log(tmp_path / "log.csv")
    after = np.flatnonzero(log.col("mode") == MODES.index("lift"))[-1]
    xy = log.cols("sp_x", "sp_y")[after:]
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    assert np.max(np.linalg.norm(xy - xy[0], axis=1)) < 0.005  # no sideways move (it was 12 cm)
    assert "goto" not in _modes(log)[_modes(log).index("lift"):]


def test_values_reach_cflib_rounded_not_truncated() -> None:
    v = np.array([0.0019, -0.0019, 0.0004, -0.0006, 1.2345, 0.0])
    sent = cflib_values(v)
    assert [int(x * 1000) for x in sent] == [2, -2, 0, -1, 1234, 0]  # cflib's int(v * 1000)
    assert [int(x * 1000) for x in v] == [1, -1, 0, 0, 1234, 0]  # what truncation alone gave
    rng = np.random.default_rng(0).uniform(-30, 30, 10000)
    assert all(int(a * 1000) == round(b * 1000) for a, b in zip(cflib_values(rng), rng, strict=True))
    assert math.isclose(cflib_values(np.array([40.0]))[0], 32.7675)


def test_a_settings_file_with_the_retired_handover_time_still_loads(tmp_path) -> None:  # noqa: ANN001
    from magnasketch.config import load_config

    toml = tmp_path / "old.toml"
    toml.write_text("[flight]\nhandover_valid_ms = 200\ntakeoff_height_m = 0.2\n")
    assert load_config(toml_path=toml).flight.takeoff_height_m == 0.2


def test_an_error_while_landing_does_not_stream_again(tmp_path) -> None:  # noqa: ANN001
    """Once the high-level landing has the drone, a low-level setpoint would stop it (and lift
    the drone back up): after an exception there, the flight only asks for the landing again."""
    seq, b, v = _fly(tmp_path, _cfg())
    sent_after = []
    orig_send = b.send_full_state

    def send(*a) -> None:  # noqa: ANN002
        if seq._handed_over:
            sent_after.append(a)
        orig_send(*a)

    def boom(msg: str) -> None:
        if msg.startswith("land:"):
            raise RuntimeError("sensor glitch while landing")

    b.send_full_state = send  # type: ignore[method-assign]
    seq._on_event = boom
    with pytest.raises(RuntimeError, match="while landing"):
        seq.run()
    assert sent_after == []
    v.advance(4.0)
    assert not v.motors().any() and "crashed" not in v.status
