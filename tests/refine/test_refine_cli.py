"""``magnasketch refine`` as a user runs it: bad input in one line, and end to end over UDP
against the virtual Crazyflie with a drone the client does not know."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from refine_helpers import FAST_FLIGHT, nominal_config, perturbed_config

from magnasketch.refine import read_draw_output
from magnasketch.trajectory import read_trajectory


def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "magnasketch", *args], capture_output=True,
                          text=True, timeout=timeout)  # fmt: skip


def _one_error_line(res: subprocess.CompletedProcess[str]) -> str:
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    errs = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert len(errs) == 1, res.stderr
    return errs[0]


def test_a_folder_that_is_not_a_draw_output_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "setpoints.csv").write_text("t,x\n0,1\n")
    (broken / "reference.csv").write_text("t,x\n0,1\n")
    for folder, says in [
        (tmp_path / "empty", "not a 'magnasketch draw' output folder"),
        (tmp_path / "missing", "is not a folder"),
        (broken, "not a usable 'draw' output"),
    ]:
        line = _one_error_line(run("refine", str(folder), "--uri", "sim://", "--yes"))
        assert says in line, line


@pytest.fixture
def serve():  # noqa: ANN201
    """``serve(vehicle, **kw)`` -> a started VirtualCrazyflieServer, stopped at teardown."""
    from magnasketch.crtp.server import VirtualCrazyflieServer

    started = []

    def make(vehicle, **kw):  # noqa: ANN001, ANN202
        srv = VirtualCrazyflieServer(vehicle, port=0, **kw).start()
        started.append(srv)
        return srv

    yield make
    for s in started:
        if s._running.is_set():
            s.stop()


def _toml(values: dict[str, dict[str, object]]) -> str:
    lines = []
    for section, kv in values.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in kv.items()]
    return "\n".join(lines) + "\n"


def test_refine_over_udp_against_a_hidden_drone(folder: Path, serve, tmp_path: Path) -> None:  # noqa: ANN001
    from magnasketch.sim.vehicle import VirtualCrazyflie

    d = read_draw_output(folder)
    start = (float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1]))
    hidden = perturbed_config(nominal_config())  # the server's drone: the client never sees it
    srv = serve(VirtualCrazyflie(hidden, seed=0, start_xy=start), out_dir=tmp_path / "server",
                strokes=folder / "strokes.svg")  # fmt: skip
    user = tmp_path / "nominal.toml"  # what the user believes: the nominal drone
    user.write_text(_toml({"flight": FAST_FLIGHT, "sim": {"noise": "none"}}))
    res = run("refine", str(folder), "--uri", srv.uri, "--flights", "2", "--yes", "-c", str(user))
    srv.stop()
    assert res.returncode in (0, 1), (res.stdout[-3000:], res.stderr[-3000:])
    assert "tip error mean / p95" in res.stdout
    rows = list(csv.DictReader((folder / "refine" / "summary.csv").open()))
    assert len(rows) == 2 and all(r["status"] in ("landed", "aborted") for r in rows), rows
    # the server recorded both flights from its truth, and the drone came down both times
    flights = sorted((tmp_path / "server").glob("flight_*"))
    assert len(flights) == 2
    for f in flights:
        assert json.loads((f / "flight.json").read_text())["status"] == "landed"
        assert (f / "metrics.json").is_file()
    client = [json.loads((folder / "refine" / f"flight_{k}" / "flight.json").read_text())
              for k in (1, 2)]  # fmt: skip
    if any(r["status"] != "landed" for r in rows):
        # only a machine too loaded to fly in real time: the drone fell behind its setpoints
        assert all(c["skipped_setpoints"] > 0 for c, r in zip(client, rows, strict=True)
                   if r["status"] != "landed"), (rows, client)  # fmt: skip
        assert all("from the drawing" in r["reason"] for r in rows if r["status"] != "landed")
        pytest.skip(f"the machine fell behind real time ({[c['skipped_setpoints'] for c in client]} "
                    "setpoints skipped): the bound landed those flights early, as it should")  # fmt: skip
    assert res.returncode == 0
    e1, e2 = (float(r["tip_error_mean_mm"]) for r in rows)
    # learned over the link, from the estimate alone; less than in-process (2.1 -> 0.9 mm): the
    # telemetry reaches the log a few ms late, which the learning cannot tell from a lag
    assert e2 < 0.9 * e1, rows
    assert rows[1]["learned"] == "1"
    assert np.allclose(read_trajectory(folder / "setpoints.csv").command,
                       read_trajectory(folder / "refine" / "flight_2" / "setpoints.csv").command)  # fmt: skip
    assert (folder / "setpoints.before-refine.csv").is_file()
