"""`magnasketch simulate` end to end: its outputs and metrics, bad-input errors, crash handling."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from magnasketch.flightlog import MODES, read_flight_log
from magnasketch.trajectory import TRAJECTORY_HEADER, Trajectory, write_trajectory


def line_trajectory(n: int = 300, z: float = -0.002) -> Trajectory:
    """3 s along x on the board at 3 cm/s, pen down."""
    t = np.arange(n) * 0.01
    x = np.zeros((n, 13))
    x[:, 0] = -0.045 + 0.03 * t
    x[:, 2] = z
    x[:, 3] = 1.0
    x[:, 7] = 0.03
    return Trajectory(t, x, np.zeros((n, 3)), np.full((n, 4), 0.56))


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "magnasketch", "simulate", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_simulate_writes_log_ink_metrics(tmp_path: Path) -> None:
    traj = tmp_path / "line.csv"
    write_trajectory(line_trajectory(), traj)
    out = tmp_path / "run"
    r = run_cli(str(traj), "-o", str(out), "--seed", "1", "--noise", "none")
    assert r.returncode == 0, r.stderr
    assert "temporal error mean" in r.stdout
    m = json.loads((out / "metrics.json").read_text())
    for key in ("temporal_error_mean_m", "spatial_error_mean_m", "spatial_error_p95_m", "coverage",
                "stray_ink_m", "max_tilt_deg", "min_motor", "max_motor", "flight_s"):  # fmt: skip
        assert key in m
    assert m["status"] == "ok"
    assert set(m["temporal_error_mean_m"]) == {"x", "y", "z"}
    assert 0.005 < m["temporal_error_mean_m"]["x"] < 0.05  # ~v/Kp lag of the stock PID
    assert m["coverage"] > 0.6 and m["max_tilt_deg"] < 10
    assert 0.3 < m["min_motor"] <= m["max_motor"] < 1.0
    log = read_flight_log(out / "log.csv")
    modes = set(log.col("mode").astype(int))
    assert {MODES.index(k) for k in ("takeoff", "goto", "hold", "draw", "land")} <= modes
    from PIL import Image

    img = Image.open(out / "ink.png")
    assert img.size[0] >= 0.40 / 0.0005  # board width at <= 0.5 mm per pixel


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("a,b\n1,2\n", "lacks column"),
        (",".join(TRAJECTORY_HEADER) + "\n" + ",".join(["nan"] * 21) + "\n", "NaN"),
        (
            ",".join(TRAJECTORY_HEADER) + "\n"
            + "\n".join(",".join([str(t)] + ["0"] * 3 + ["1"] + ["0"] * 16) for t in (0, 0.01, 0.05))
            + "\n",
            "uniformly",
        ),
        (
            ",".join(TRAJECTORY_HEADER) + "\n"
            + "\n".join(",".join([str(t), "5", "0", "0", "1"] + ["0"] * 16) for t in (0, 0.01, 0.02))
            + "\n",
            "flight volume",
        ),
    ],
)  # fmt: skip
def test_bad_trajectories_give_one_line_exit_2(tmp_path: Path, content: str, message: str) -> None:
    from typer.testing import CliRunner

    from magnasketch.cli import app
    from magnasketch.errors import UserError

    f = tmp_path / "bad.csv"
    f.write_text(content)
    res = CliRunner().invoke(app, ["simulate", str(f), "-o", str(tmp_path / "r")])
    assert isinstance(res.exception, UserError)
    assert message in str(res.exception) and "\n" not in str(res.exception)
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_unknown_controller_exit_code_2_no_traceback(tmp_path: Path) -> None:
    traj = tmp_path / "line.csv"
    write_trajectory(line_trajectory(10), traj)
    r = run_cli(str(traj), "-o", str(tmp_path / "r"), "--controller", "lqr")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "unknown controller" in r.stderr


def test_crash_ends_run_with_status_and_keeps_log(tmp_path: Path) -> None:
    from magnasketch.config import load_config
    from magnasketch.paper.fly import fly_paper

    cfg = load_config(overrides={"sim": {"crash_tilt_deg": 3.0}})  # any real manoeuvre "flips"
    traj = line_trajectory()
    traj.x[:, 0] += np.where(traj.t > 1.0, 0.15, 0.0)  # a 15 cm jump mid-drawing
    res = fly_paper(cfg, traj, tmp_path, noise="none")
    assert res.status.startswith("crashed: flipped")
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["status"] == res.status
    log = read_flight_log(tmp_path / "log.csv")
    assert len(log.data) > 100 and (tmp_path / "ink.png").exists()


def test_hl_baseline_flies_one_go_to_per_waypoint(tmp_path: Path) -> None:
    from magnasketch.config import load_config
    from magnasketch.paper.fly import fly_paper
    from magnasketch.reference import Reference

    n = 200
    pts = np.column_stack([np.linspace(-0.05, 0.05, n), np.zeros(n), np.zeros(n)])
    z = np.zeros((n, 3))
    ref = Reference(np.arange(n) * 0.01, pts, z, z, np.zeros(n), np.ones(n))
    res = fly_paper(load_config(), ref, tmp_path, noise="none")
    assert res.status == "ok"
    log = read_flight_log(tmp_path / "log.csv")
    draw = log.col("mode") == MODES.index("draw")
    assert draw.sum() == n  # one row per waypoint, holding the waypoint sent
    assert np.allclose(log.cols("sp_x", "sp_y")[draw], pts[:, :2], atol=1e-6)
    # 0.1 m at 0.075 m/s: about 1.3 s of drawing
    t = log.col("t")[draw]
    assert t[-1] - t[0] == pytest.approx(0.1 / 0.075, abs=0.05)


def test_strokes_option_sets_the_intended_path(tmp_path: Path) -> None:
    """A strokes.svg 1 cm beside the flown line: coverage drops, spatial error ~1 cm."""
    from typer.testing import CliRunner

    from magnasketch.cli import app
    from magnasketch.drawing.model import Drawing
    from magnasketch.drawing.strokes_svg import write_strokes_svg

    traj = tmp_path / "line.csv"
    write_trajectory(line_trajectory(), traj)
    svg = tmp_path / "strokes.svg"
    write_strokes_svg(Drawing((np.array([[-0.04, 0.01], [0.04, 0.01]]),)), svg)
    out = tmp_path / "run"
    res = CliRunner().invoke(
        app, ["simulate", str(traj), "-o", str(out), "--noise", "none", "--strokes", str(svg)]
    )
    assert res.exit_code == 0, res.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["coverage"] < 0.1
    assert 0.007 < m["ink_to_stroke_mean_m"] < 0.013


def test_radio_latency_and_loss(tmp_path: Path) -> None:
    from magnasketch.config import load_config
    from magnasketch.sim.vehicle import VirtualCrazyflie

    def run(**sim: float) -> VirtualCrazyflie:
        cfg = load_config(overrides={"sim": sim})
        cf = VirtualCrazyflie(cfg, noise="none", seed=2)
        cf.hl_takeoff(0.3, 2.0)
        cf.advance(5.0)
        for k in range(100):
            cf.setpoint_position(0.001 * k, 0.0, 0.3, 0.0)
            cf.advance(0.01)
        return cf

    a = run()
    b = run(radio_latency_s=0.05)
    # the setpoint in force is the one sent 50 ms (5 setpoints) earlier
    assert b.sp.pos[0] == pytest.approx(a.sp.pos[0] - 0.005)
    c = run(radio_loss=0.5)
    assert c.status == "ok" and c.sp.kind == "position"  # half lost: still well under the watchdog


def test_paper_preset_cannot_take_off(tmp_path: Path) -> None:
    """The paper's constant 2 N magnet is 4x the Crazyflie's thrust: the run says so."""
    from magnasketch.config import load_config
    from magnasketch.paper.fly import fly_paper

    res = fly_paper(load_config("paper"), line_trajectory(50), tmp_path, noise="none")
    assert res.status.startswith("failed: did not take off")
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == res.status


def test_a_short_paper_style_take_off_is_not_a_failed_one(tmp_path: Path) -> None:
    """The paper's scripts take off in 0.5 s and go on at once: still climbing is not failing."""
    from magnasketch.config import load_config, override
    from magnasketch.paper.fly import fly_paper

    cfg = override(load_config(), {"paper": {"takeoff_duration_s": 0.5, "settle_s": 0.0,
                                             "takeoff_height_m": 0.46}})  # fmt: skip
    res = fly_paper(cfg, line_trajectory(50), tmp_path, noise="none")
    assert res.status == "ok", res.status


def test_mellinger_uses_the_feedforward_the_pid_drops(tmp_path: Path) -> None:
    """Same circle, same sequence: Mellinger's temporal error is a fraction of the PID's."""
    from magnasketch.config import load_config
    from magnasketch.paper.fly import fly_paper
    from magnasketch.simspeed import circle_trajectory

    cfg = load_config(overrides={"sim": {"mel_mass_thrust": 0.0}})
    traj = circle_trajectory(800, r=0.08, period_s=8.0)
    te = {}
    for c in ("pid", "mellinger"):
        res = fly_paper(cfg, traj, tmp_path / c, controller=c, noise="none")
        assert res.status == "ok"
        te[c] = np.hypot(
            res.metrics["temporal_error_mean_m"]["x"], res.metrics["temporal_error_mean_m"]["y"]
        )
    assert te["pid"] > 0.03  # ~ v / Kp = 6 cm/s / 2 per s
    assert te["mellinger"] < 0.35 * te["pid"]
