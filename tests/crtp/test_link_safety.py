"""Over UDP with stock cflib, against the virtual Crazyflie behaving as the firmware does: a link
lost in the take-off, a yawed board, the radio's downlink budget, the dry run's parameter report."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from helpers import fast_config, figure8, with_pos

from magnasketch.board import BoardPose
from magnasketch.flight.crazyflie import CflibBackend
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.sim.vehicle import VirtualCrazyflie
from magnasketch.trajectory import write_trajectory

BOARD = BoardPose((0.3, -0.15, 0.05), math.radians(30))
MAGNASKETCH = str(Path(sys.executable).with_name("magnasketch"))


def _raised(traj):  # noqa: ANN001, ANN202
    return with_pos(traj, traj.pos + [0.0, 0.0, 0.05])


def test_link_lost_in_the_take_off_does_not_leave_it_hovering(serve, tmp_path) -> None:  # noqa: ANN001
    cfg = fast_config(controller="pid")
    v = VirtualCrazyflie(fast_config("cf21-free"), seed=2)
    srv = serve(v)
    backend = CflibBackend(srv.uri, cfg)

    def kill_when_up() -> None:  # watches the drone, not the commands: any way of taking off
        while srv._running.is_set():
            with srv._lock:
                up = float(v.true_state()[2]) > v.floor_z + 0.03
            if up:
                srv.kill()  # 3 cm up in the take-off: silent, like a radio out of range
                return
            time.sleep(0.002)

    threading.Thread(target=kill_when_up, daemon=True).start()
    r = FlightSequence(backend, _raised(figure8()), cfg, tmp_path / "log.csv").run()
    assert r.status == "link_lost" and r.took_off
    z_air = float(v.true_state()[2])
    assert z_air > v.floor_z + 0.01  # it was in the air when the link went
    v.advance(3.0)  # what the drone does on its own from here
    assert not v.motors().any(), "still flying 3 s after the link was lost"
    assert float(v.true_state()[2]) < v.floor_z + 0.005


def test_a_yawed_board_does_not_turn_the_drone_near_the_ground(serve, tmp_path) -> None:  # noqa: ANN001
    cfg = fast_config()
    v = VirtualCrazyflie(fast_config("cf21-free"), seed=3)
    srv = serve(v, board=BOARD)
    r = FlightSequence(CflibBackend(srv.uri, cfg, BOARD), _raised(figure8()), cfg,
                       tmp_path / "log.csv").run()  # fmt: skip
    assert r.status == "landed", r.reason
    log = read_flight_log(tmp_path / "log.csv")
    m = log.col("mode").astype(int)
    near = np.isin(m, [MODES.index("takeoff"), MODES.index("land")])
    yaw = log.col("yaw_deg")[near]
    assert np.nanmax(np.abs(yaw)) < 3.0  # the board frame's heading is kept (world yaw 30 deg)


def test_the_log_fits_the_radio_and_losses_are_counted(serve, tmp_path) -> None:  # noqa: ANN001
    cfg = fast_config()
    v = VirtualCrazyflie(fast_config("cf21-free"), seed=5)
    srv = serve(v)
    r = FlightSequence(CflibBackend(srv.uri, cfg), _raised(figure8(duration_s=2.0)), cfg,
                       tmp_path / "log.csv").run()  # fmt: skip
    assert r.status == "landed", r.reason
    # 420 of the link's 500 packets/s: nothing lost on a quiet machine; a loaded one may delay
    # the server's thread, so allow a trace (the old six 100 Hz blocks lost ~17 %)
    expected = 420 * r.rows / 100
    assert srv.log_dropped <= 0.01 * expected and r.log_packets_dropped <= 0.01 * expected

    # a link that loses a tenth of the packets: the client counts what went missing
    srv2 = serve(VirtualCrazyflie(fast_config("cf21-free"), seed=5), drop=0.1, seed=1)
    r2 = FlightSequence(CflibBackend(srv2.uri, cfg), _raised(figure8(duration_s=2.0)), cfg,
                        tmp_path / "log2.csv").run()  # fmt: skip
    assert r2.status == "landed", r2.reason
    assert r2.log_packets_dropped > 0.5 * srv2.dropped


def test_dry_run_prints_the_parameters_it_would_set(serve, tmp_path) -> None:  # noqa: ANN001
    traj_path = tmp_path / "f8.csv"
    write_trajectory(figure8(), traj_path)
    srv = serve(VirtualCrazyflie(fast_config(), seed=0))
    p = subprocess.run([MAGNASKETCH, "fly", str(traj_path), "--uri", srv.uri, "--dry-run",
                        "--controller", "mellinger"],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "parameter stabilizer.controller: found 1, will set 2" in out
    assert "parameter ctrlMel.mass: found 0.029, will set 0.033885" in out
    assert "Lighthouse base stations 0b11" in out and "supervisor: 0x" in out
    assert out.index("parameter ctrlMel.mass") < out.index("nothing was armed")
    assert {i.args[0] for i in srv.record.items() if i.kind == "param"} == {
        "kalman.resetEstimation"
    }  # nothing else written
