"""identify + refine on drones the client does not know, over UDP with stock cflib (not run in CI).

    python benchmarks/refine.py [--drawings text:hi,example:cat,shape:figure8] [--drones default]
        [--flights 3] [--out out/bench-refine] [--no-identify] [--unweighed] [--evals 0]
        [--in-process] [--list]

Each drone (benchmarks/refine_drones.py) is a TOML given only to a ``magnasketch sim-server -c
hidden.toml -o DIR --strokes S.svg`` (the client never reads it). For each drawing and drone, on
one server:

1. ``fly`` the setpoints of ``magnasketch draw`` with the nominal configuration: the nominal
   learning, without identify or refine;
2. ``magnasketch identify --uri udp://... --mass-kg M -o drone.toml`` (once per drone, reused for
   the other drawings; ``--mass-kg`` is the weighed mass, as the README asks; ``--unweighed``
   leaves it out);
3. ``magnasketch draw SPEC -c drone.toml``: the simulator's learning on the identified drone;
4. ``magnasketch refine DRAWN --uri udp://... -c drone.toml --flights N --yes``: its flight 1
   flies step 3's setpoints (identify alone), the last one what refine learned.

The server scores every flight from the simulator's truth (``flight_NNN/metrics.json``); the
table shows it aligned (the shape after the best rigid fit, as ``fly`` scores it). Targets after
identify and refine: spatial mean <= 1.0 mm, p95 <= 3 mm, coverage >= 98 %, stray ink <= 1 % of
the ink length; after identify alone: p95 <= 5 mm, coverage >= 95 %. ``--no-identify`` skips
steps 2-3 (refine with the nominal configuration). ``--evals E`` then flies step 3's and the kept
setpoints E times more each, alternately.

``--in-process``: the same with the hidden drone flown in simulated time in this process (the
server's latency and loss as ``sim.radio_latency_s`` / ``radio_loss``), for numbers a loaded
machine cannot spoil.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from refine_drones import DEFAULT, DRONES, hidden_config, hidden_toml  # noqa: E402


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cli(*args: str, **kw) -> subprocess.CompletedProcess[str]:  # noqa: ANN003
    return subprocess.run([sys.executable, "-m", "magnasketch", *args], capture_output=True,
                          text=True, **kw)  # fmt: skip


def draw_once(spec: str, out: Path, config: Path | None = None) -> Path:
    """``magnasketch draw spec -o out [-c config]`` (its stages are reused when unchanged)."""
    t = time.monotonic()
    res = _cli("draw", spec, "-o", str(out), *(["-c", str(config)] if config else []))
    if res.returncode != 0:
        sys.exit(f"draw {spec} {config or ''} failed:\n{res.stderr}")
    print(f"# draw {spec} {config or ''}: {time.monotonic() - t:.0f} s", flush=True)
    return out


def _copy_drawn(drawn: Path, folder: Path) -> Path:
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(drawn, folder, ignore=shutil.ignore_patterns("refine", "*.before-refine.csv"))
    return folder


def _start_xy(folder: Path) -> tuple[float, float]:
    from magnasketch.trajectory import read_trajectory

    sp = read_trajectory(folder / "setpoints.csv")
    return float(sp.pos[0, 0]), float(sp.pos[0, 1])


def _kept_and_skipped(folder: Path, summary: list[dict]) -> tuple[int, list[int]]:
    import numpy as np

    from magnasketch.trajectory import read_trajectory

    kept = 1
    if (folder / "setpoints.before-refine.csv").is_file():
        best = read_trajectory(folder / "setpoints.csv").command
        for r in summary:
            flown = read_trajectory(folder / "refine" / f"flight_{r['flight']}" / "setpoints.csv")
            if np.allclose(flown.command, best):
                kept = int(r["flight"])
    skipped = []
    for r in summary:
        fj = folder / "refine" / f"flight_{r['flight']}" / "flight.json"
        skipped.append(json.loads(fj.read_text()).get("skipped_setpoints", 0) if fj.is_file() else -1)
    return kept, skipped


def _summary(folder: Path) -> list[dict]:
    f = folder / "refine" / "summary.csv"
    return list(csv.DictReader(f.open())) if f.is_file() else []


def _truths(server_dir: Path) -> list[dict]:
    out = []
    for f in sorted(server_dir.glob("flight_*")):
        try:
            out.append(json.loads((f / "metrics.json").read_text()))
        except (OSError, ValueError):
            out.append({})
    return out


class Server:
    """A ``magnasketch sim-server`` with a hidden drone, for one drawing and drone."""

    def __init__(self, work: Path, drone: dict, strokes: Path, start: tuple[float, float]) -> None:
        (work / "hidden.toml").write_text(hidden_toml(drone))
        self.dir = work / "server"
        if self.dir.exists():
            shutil.rmtree(self.dir)
        self.port = _free_port()
        self.uri = f"udp://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "magnasketch", "sim-server", "--port", str(self.port), "-c",
             str(work / "hidden.toml"), "-o", str(self.dir), "--strokes", str(strokes),
             "--start", f"{start[0]:.4f},{start[1]:.4f}", *drone.get("server", [])],
            stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert self.proc.stderr is not None
        seen = [self.proc.stderr.readline()]
        while "listening" not in seen[-1] and seen[-1] and len(seen) < 20:
            seen.append(self.proc.stderr.readline())
        if "listening" not in seen[-1]:
            self.close()
            raise RuntimeError(f"sim-server did not start: {''.join(seen)}")

    def flights(self) -> int:
        return len(list(self.dir.glob("flight_*")))

    def close(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=30)


def identify_udp(server: Server, toml: Path, mass_kg: float | None) -> str:
    """``magnasketch identify`` on the server's drone, unless ``toml`` exists; its output."""
    if toml.is_file():
        return f"(reused {toml})"
    toml.parent.mkdir(parents=True, exist_ok=True)
    res = _cli("identify", "--uri", server.uri, "-o", str(toml), "--yes",
               *(["--mass-kg", f"{mass_kg:.6f}"] if mass_kg else []))  # fmt: skip
    (toml.parent / "identify.stdout.txt").write_text(res.stdout + res.stderr)
    if res.returncode != 0:
        raise RuntimeError(f"identify failed: {res.stderr.strip().splitlines()[-1:]}")
    return res.stdout


def run_udp(spec: str, nominal: Path, name: str, drone: dict, work: Path, a: argparse.Namespace
            ) -> dict:  # fmt: skip
    """Steps 1-4 of the module doc over UDP; the row."""
    work.mkdir(parents=True, exist_ok=True)
    start = _start_xy(nominal)
    server = Server(work, drone, nominal / "strokes.svg", start)
    toml = a.out / "drones" / name.replace(" ", "_") / "drone.toml"
    try:
        _cli("fly", str(nominal / "setpoints.csv"), "--uri", server.uri, "-o",
             str(work / "nominal_flight"), "--strokes", str(nominal / "strokes.svg"))  # fmt: skip
        n_before = server.flights()
        drawn, cfg_args = nominal, []
        if a.identify:
            mass = None if a.unweighed else hidden_config(drone, name).model.mass_kg
            identify_udp(server, toml, mass)
            drawn, cfg_args = draw_once(spec, work / "drawn-identified", toml), ["-c", str(toml)]
        folder = _copy_drawn(drawn, work / "draw")
        n_before = server.flights()
        t = time.monotonic()
        res = _cli("refine", str(folder), "--uri", server.uri, "--flights", str(a.flights),
                   "--yes", "--learn", a.learn, *cfg_args)  # fmt: skip
        took = time.monotonic() - t
        n_refine = server.flights() - n_before
        for k in range(a.evals):
            for tag in ("before", "kept"):
                f = folder / ("setpoints.before-refine.csv" if tag == "before" else "setpoints.csv")
                f = f if f.is_file() else folder / "setpoints.csv"
                _cli("fly", str(f), "--uri", server.uri, "-o", str(work / f"eval_{tag}_{k}"),
                     "--strokes", str(folder / "strokes.svg"), *cfg_args)  # fmt: skip
    finally:
        server.close()
    (work / "refine.stdout.txt").write_text(res.stdout + res.stderr)
    truth = _truths(server.dir)
    summary = _summary(folder)
    kept, skipped = _kept_and_skipped(folder, summary)
    ev = truth[n_before + n_refine:]
    return {"drone": name, "summary": summary, "nominal": truth[0] if truth else {},
            "truth": truth[n_before:n_before + n_refine], "kept": kept, "took_s": took,
            "skipped": skipped, "rc": res.returncode,
            "evals": {"before": ev[0::2], "kept": ev[1::2]}}  # fmt: skip


LEARN_Z = [True]


def identify_in_process(hidden, toml: Path, mass_kg: float | None, start: tuple[float, float]  # noqa: ANN001
                        ) -> None:  # fmt: skip
    """identify on the hidden drone flown in simulated time, unless ``toml`` exists."""
    if toml.is_file():
        return
    from magnasketch.board import BoardPose
    from magnasketch.config import load_config
    from magnasketch.flight.run import make_backend
    from magnasketch.identify.run import identify

    toml.parent.mkdir(parents=True, exist_ok=True)
    b = make_backend("sim://", hidden, BoardPose(), seed=7, start_xy=start)
    identify(b, load_config(), toml, toml.parent / "identify", mass_kg=mass_kg, echo=lambda s: None)


def run_in_process(spec: str, nominal: Path, name: str, drone: dict, work: Path,
                   a: argparse.Namespace) -> dict:  # fmt: skip
    """Steps 1-4 of the module doc with the hidden drone flown in simulated time; the row."""
    from magnasketch.board import BoardPose
    from magnasketch.config import load_config
    from magnasketch.flight.run import fly, make_backend
    from magnasketch.refine import LearningSettings, read_draw_output, refine

    work.mkdir(parents=True, exist_ok=True)
    hidden = hidden_config(drone, name)
    start = _start_xy(nominal)

    def backend(seed: int):  # noqa: ANN202
        return make_backend("sim://", hidden, BoardPose(), seed=seed, start_xy=start)

    d0 = read_draw_output(nominal)
    fly(d0.setpoints, backend(1), hidden, work / "nominal_flight", strokes=d0.strokes)
    nominal_truth = json.loads((work / "nominal_flight" / "metrics.json").read_text())
    drawn, cfg = nominal, load_config()
    if a.identify:
        toml = a.out / "drones" / name.replace(" ", "_") / "drone.toml"
        identify_in_process(hidden, toml, None if a.unweighed else hidden.model.mass_kg, start)
        drawn, cfg = draw_once(spec, work / "drawn-identified", toml), load_config(None, toml)
    folder = _copy_drawn(drawn, work / "draw")
    d = read_draw_output(folder)
    t = time.monotonic()
    res = refine(d, cfg, BoardPose(), backend, flights=a.flights, say=lambda s: None,
                 settings=LearningSettings(mode=a.learn, learn_z=LEARN_Z[0]))  # fmt: skip
    took = time.monotonic() - t
    summary = _summary(folder)
    truth = [json.loads((folder / "refine" / f"flight_{r.flight}" / "metrics.json").read_text())
             for r in res.records]  # fmt: skip
    evals_of: dict[str, list] = {"before": [], "kept": []}
    for tag, tr in (("before", d.setpoints), ("kept", res.best or d.setpoints)):
        for k in range(a.evals):  # the same seeds for both
            out = work / f"eval_{tag}_{k}"
            fly(tr, backend(100 + k), hidden, out, strokes=d.strokes)
            evals_of[tag].append(json.loads((out / "metrics.json").read_text()))
    return {"drone": name, "summary": summary, "nominal": nominal_truth, "truth": truth,
            "kept": res.best_flight or 1, "took_s": took, "skipped": [0] * len(summary), "rc": 0,
            "evals": evals_of}  # fmt: skip


def _ink(m: dict) -> str:
    if not m or "aligned_spatial_error_mean_m" not in m:
        return "      -      -      -     -"
    ink = m.get("ink_length_m") or math.nan
    stray = 100 * (m.get("aligned_stray_ink_m") or 0.0) / ink if ink else math.nan
    return (f"{m['aligned_spatial_error_mean_m'] * 1e3:6.2f} {m['aligned_spatial_error_p95_m'] * 1e3:6.2f} "
            f"{m['aligned_coverage'] * 100:6.1f} {stray:5.1f}")  # fmt: skip


def _mean_ink(ms: list[dict]) -> str:
    """:func:`_ink` of the mean over several flights' metrics."""
    ms = [m for m in ms if m and "aligned_spatial_error_mean_m" in m]
    if not ms:
        return _ink({})
    keys = ("aligned_spatial_error_mean_m", "aligned_spatial_error_p95_m", "aligned_coverage",
            "aligned_stray_ink_m", "ink_length_m")  # fmt: skip
    return _ink({k: sum(float(m.get(k) or 0.0) for m in ms) / len(ms) for k in keys})


def eval_table(drawing: str, rows: list[dict]) -> list[str]:
    """draw's setpoints against the kept ones, each flown on the same seeds (means)."""
    n = max((len(r.get("evals", {}).get("before", [])) for r in rows), default=0)
    if not n:
        return []
    out = [f"### {drawing}: draw's setpoints vs refine's, each flown {n} times (mean)", "",
           "| drone | draw's setpoints: mean / p95 mm, cov %, stray % | refined: mean / p95 mm, "
           "cov %, stray % |", "|---|---|---|"]  # fmt: skip
    for r in rows:
        ev = r.get("evals", {})
        out.append(f"| {r['drone']} | {_mean_ink(ev.get('before', []))} | "
                   f"{_mean_ink(ev.get('kept', []))} |")  # fmt: skip
    return out


def meets(m: dict, final: bool) -> bool:
    """The issue's targets: after identify and refine (``final``), or after identify alone."""
    if not m or "aligned_spatial_error_mean_m" not in m:
        return False
    mean, p95 = m["aligned_spatial_error_mean_m"] * 1e3, m["aligned_spatial_error_p95_m"] * 1e3
    cov = m["aligned_coverage"] * 100
    ink = m.get("ink_length_m") or math.nan
    stray = 100 * (m.get("aligned_stray_ink_m") or 0.0) / ink
    if final:
        return mean <= 1.0 and p95 <= 3.0 and cov >= 98.0 and stray <= 1.0
    return p95 <= 5.0 and cov >= 95.0


def table(drawing: str, rows: list[dict], identified: bool) -> list[str]:
    """Markdown table lines for one drawing: mean / p95 mm, coverage %, stray ink % per column."""
    first = "identify alone" if identified else "refine flight 1"
    out = [f"## {drawing}", "",
           f"| drone | nominal learning | {first} | {'identify + ' if identified else ''}refine, "
           "last flight | targets met | est. tip error per flight (mm) | kept | status | skip |",
           "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        s, tr = r["summary"], r["truth"]
        f1, last = (tr[0] if tr else {}), (tr[-1] if tr else {})
        ok = ("yes" if meets(f1, False) else "no") + " / " + ("yes" if meets(last, True) else "no")
        est = " -> ".join(x["tip_error_mean_mm"] or "-" for x in s)
        status = ",".join("ok" if x["status"] == "landed" else x["status"] for x in s)
        out.append(f"| {r['drone']} | {_ink(r.get('nominal', {}))} | {_ink(f1)} | {_ink(last)} | "
                   f"{ok} | {est} | {r['kept']} | {status} | {','.join(map(str, r['skipped']))} |")  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--drawings", default="text:hi,example:cat,shape:figure8")
    ap.add_argument("--drones", default="default", help="comma-separated names (see --list), "
                    "default or all")  # fmt: skip
    ap.add_argument("--flights", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench-refine")
    ap.add_argument("--list", action="store_true", help="list the drones and exit")
    ap.add_argument("--learn", default="structured", help="refine --learn: structured or free")
    ap.add_argument("--evals", type=int, default=0,
                    help="then fly the first and the kept setpoints this many times each")  # fmt: skip
    ap.add_argument("--in-process", action="store_true",
                    help="fly the hidden drones in simulated time in this process (no UDP)")  # fmt: skip
    ap.add_argument("--no-identify", dest="identify", action="store_false",
                    help="refine draw's nominal setpoints with the nominal configuration")  # fmt: skip
    ap.add_argument("--unweighed", action="store_true", help="identify without --mass-kg")
    ap.add_argument("--no-learn-z", action="store_true", help="in-process: leave the height alone")
    a = ap.parse_args()
    LEARN_Z[0] = not a.no_learn_z
    if a.list:
        for k, v in DRONES.items():
            print(f"{k}: {json.dumps(v)}")
        return
    names = {"all": list(DRONES), "default": DEFAULT.split(",")}.get(
        a.drones, [n.strip() for n in a.drones.split(",")])  # fmt: skip
    unknown = [n for n in names if n not in DRONES]
    if unknown:
        sys.exit(f"unknown drones {unknown}: see --list")
    lines: list[str] = []
    for spec in a.drawings.split(","):
        tag = spec.replace(":", "_").replace("/", "_")
        nominal = draw_once(spec, a.out / tag / "drawn")
        rows = []
        for name in names:
            how = run_in_process if a.in_process else run_udp
            r = how(spec, nominal, name, DRONES[name], a.out / tag / name.replace(" ", "_"), a)
            rows.append(r)
            print(f"# {spec} / {name}: {r['took_s']:.0f} s, rc {r['rc']}", flush=True)
        block = table(spec, rows, a.identify) + [""] + eval_table(spec, rows)
        print("\n".join(block), flush=True)
        lines += [*block, ""]
        (a.out / "table.md").write_text("\n".join(lines) + "\n")
        (a.out / f"{tag}.json").write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
