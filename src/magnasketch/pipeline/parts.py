"""``draw`` of a drawing longer than a battery: the stages per part, the flight part by part.

A drawing that fits one battery (with ``battery.reserve``) changes nothing: its output folder is
as it always was. A longer one (:func:`magnasketch.planning.parts.split_plan`) keeps the whole
drawing's ``strokes.svg``, ``preview.png`` and ``reference.csv`` in ``OUT/`` and gets
``OUT/parts/manifest.json`` and ``OUT/parts/part_K/`` (K = 1, 2, ...), each a draw folder of its
own stages (``strokes.svg``, ``reference.csv``, ``trajectory.csv``, ``setpoints.csv`` learned in
the simulator for that part, and after the flight ``log.csv``, ``flight.json``, ``ink.png``,
``metrics.json``). ``OUT/log.csv`` joins the parts' logs, ``OUT/ink.png`` is the whole board's
ink, ``OUT/metrics.json`` scores it against every stroke and adds ``parts`` and ``joins``; there
is no ``OUT/trajectory.csv`` or ``OUT/setpoints.csv`` (nothing to fly on one battery).
"""

from __future__ import annotations

import html
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from magnasketch.fileio import atomic_write_text
from magnasketch.flight.parts import MANIFEST, PartFlight, fly_parts, join_logs
from magnasketch.pipeline.cache import stage_key
from magnasketch.pipeline.stages import DrawRun
from magnasketch.planning.battery import BatteryModel
from magnasketch.planning.parts import PartPlan, refuse_early, split_plan
from magnasketch.results.parts_metrics import whole_metrics

if TYPE_CHECKING:
    from magnasketch.drawing import Drawing
    from magnasketch.reference import Reference

SINGLE_ONLY = ("trajectory.csv", "setpoints.csv")
"""Files of a one-battery draw that a draw in parts must not leave behind (they would fly it)."""


def check_battery(run: DrawRun, drawing: Drawing) -> BatteryModel:
    """The battery for ``run``; UserError (one line) if ``drawing`` needs more than
    ``battery.max_parts`` batteries, from its length alone (before any planning)."""
    battery = BatteryModel.from_config(run.cfg)
    refuse_early(drawing, run.cfg, battery)
    return battery


def split(run: DrawRun, drawing: Drawing, battery: BatteryModel) -> PartPlan:
    """The drawing's parts (one if it fits a battery), said before anything flies. Split as
    ``strokes.svg`` stores it, so that a re-run, which reads it back, cuts at the same points."""
    from magnasketch.drawing import read_strokes_svg

    if drawing.pen_down_m > 0 and run.files["strokes.svg"].is_file():
        drawing = read_strokes_svg(run.files["strokes.svg"])
    pp = split_plan(drawing, run.cfg, battery)
    if len(pp.parts) == 1:
        p = pp.parts[0]
        run.say(f"battery: {p.flight_s / 60:.1f} min of flight, {battery.share(p.flight_s) * 100:.0f} % "
                f"of a battery ({battery.budget_s / 60:.1f} min with {battery.reserve * 100:.0f} % reserve)")  # fmt: skip
        stale = run.out / "parts" / MANIFEST
        if stale.is_file():  # an earlier draw into this folder was in parts
            stale.unlink()
    else:
        for line in pp.lines():
            run.say(line)
    return pp


def run_parts(run: DrawRun, pp: PartPlan, drawing: Drawing, notes: list[str], strokes_key: str,
              ref: Reference, *, uri: str, seed: int, horizon: int | None,
              ask: Callable[[str], bool] | None) -> dict[str, Any]:  # fmt: skip
    """Every stage per part, the flight part by part, the joined log, metrics and report;
    returns the whole drawing's metrics."""
    from magnasketch.drawing import write_strokes_svg
    from magnasketch.pipeline import stages

    for name in SINGLE_ONLY:
        (run.out / name).unlink(missing_ok=True)
    for st in ("optimize", "setpoints", "fly"):
        run.cache.drop(st)
    flights, keys = [], []
    for part in pp.parts:
        prun = DrawRun.open(run.spec, run.out / "parts" / f"part_{part.index}", run.cfg, run.say,
                            run.progress)  # fmt: skip
        write_strokes_svg(part.drawing, prun.files["strokes.svg"])
        run.say(f"part {part.index} of {len(pp.parts)}:")
        pkey = stage_key("part", strokes_key, part.index, part.start, part.end)
        pref, rkey = stages.reference(prun, part.drawing, pkey)
        traj, tkey = stages.trajectory(prun, pref, rkey, horizon)
        sp, skey = stages.setpoints(prun, traj, pref, tkey)
        run.reused += [f"{s} (part {part.index})" for s in prun.reused]
        flights.append(PartFlight(part.index, prun.out, sp, [np.asarray(s) for s in part.drawing.strokes],
                                  part.flight_s))  # fmt: skip
        keys.append(skey)
    fly_file = "setpoints.csv" if run.cfg.flight.setpoints == "compensated" else "trajectory.csv"
    _write_manifest(run.out / "parts" / MANIFEST, pp, fly_file)
    metrics = _fly(run, pp, flights, drawing, keys, uri, seed, ask)
    _report(run, drawing, ref, metrics, notes, pp)
    return metrics


def _write_manifest(path: Path, pp: PartPlan, fly_file: str) -> None:
    b = pp.battery
    man = {
        "version": 1,
        "battery": {"time_to_low_s": b.time_to_low_s, "budget_s": b.budget_s, "reserve": b.reserve,
                    "power_W": b.power_W, "low_V": b.low_V},  # fmt: skip
        "parts": [
            {"index": p.index, "folder": f"part_{p.index}", "setpoints": fly_file,
             "strokes": len(p.drawing.strokes),
             "start": list(p.start), "end": list(p.end), "plan_s": p.plan_s,
             "flight_s": p.flight_s, "energy_J": b.energy_J(p.flight_s),
             "join_xy_m": p.join_xy}
            for p in pp.parts
        ],
    }  # fmt: skip
    atomic_write_text(path, json.dumps(man, indent=1) + "\n")


def _fly(run: DrawRun, pp: PartPlan, flights: list[PartFlight], drawing: Drawing, keys: list[str],
         uri: str, seed: int, ask: Callable[[str], bool] | None) -> dict[str, Any]:  # fmt: skip
    from dataclasses import asdict

    from magnasketch.board import BoardPose
    from magnasketch.errors import UserError
    from magnasketch.flight.run import make_backend

    cfg = run.cfg
    key = stage_key("fly-parts", keys, uri, seed, asdict(cfg.sim), asdict(cfg.flight),
                    asdict(cfg.model), asdict(cfg.battery))  # fmt: skip
    if uri == "sim://" and run.cache.fresh("fly-parts", key, "log.csv", "ink.png", "metrics.json"):
        run.reused.append("fly")
        return json.loads(run.files["metrics.json"].read_text())
    run.cache.drop("fly-parts")
    backend = make_backend(uri, cfg, BoardPose.from_config(cfg.flight), seed=seed,
                           start_xy=tuple(cfg.battery.parking_xy_m))  # fmt: skip
    n = sum(len(f.setpoints) for f in flights)
    with run.progress("flying the parts", n) as advance:
        results = fly_parts(flights, backend, cfg, ask=None if uri == "sim://" else ask, say=run.say)
        advance(n, n)
    folders = [f.folder for f in flights[: len(results)]]
    join_logs(folders, run.files["log.csv"])
    backend.write_ink(run.files["ink.png"], run.files["log.csv"])
    metrics = whole_metrics(run.files["log.csv"], drawing.strokes, flights, results,
                            pp.battery.share)
    atomic_write_text(run.files["metrics.json"], json.dumps(metrics, indent=2, default=_num) + "\n")
    done = len(results) == len(flights) and all(r.status == "landed" for r in results)
    if uri == "sim://" and done:
        run.cache.store("fly-parts", key)
    if not done:
        last = results[-1] if results else None
        why = f"{last.status}: {last.reason}" if last is not None else "not flown"
        raise UserError(f"the drawing in parts stopped at part {len(results)} ({why}); logs in "
                        f"{run.out / 'parts'}, fly the rest with 'fly {run.out} --from-part N'")  # fmt: skip
    return metrics


def _num(o: Any) -> Any:
    from magnasketch.flight.run import json_default

    return json_default(o)


def _report(run: DrawRun, drawing: Drawing, ref: Reference, metrics: dict[str, Any],
            notes: list[str], pp: PartPlan) -> None:  # fmt: skip
    from magnasketch.flightlog import read_flight_log
    from magnasketch.model.equilibrium import in_contact
    from magnasketch.results.report import write_report

    cfg, files = run.cfg, run.files
    extent = metrics.get("ink_extent_m")
    write_report(
        run.out, drawing=drawing, reference=ref, trajectory=None,
        log=read_flight_log(files["log.csv"]) if files["log.csv"].is_file() else None,
        metrics=metrics, ink_png=files["ink.png"] if files["ink.png"].is_file() else None,
        ink_extent_m=extent if isinstance(extent, list) else None,
        hover_u=float(in_contact(cfg.model, cfg.planning.preload_m)[1][0]),
        u_bounds=(cfg.model.u_min, cfg.model.u_max), title=f"Magnasketch: {run.spec}",
        cfg=cfg.results, drawing_notes=notes, parts_html=parts_html(pp, metrics),
    )  # fmt: skip


def parts_html(pp: PartPlan, metrics: dict[str, Any]) -> str:
    """The parts table and the joins table for the report."""

    def f(v: Any, scale: float = 1.0, fmt: str = "{:.1f}") -> str:
        return fmt.format(v * scale) if isinstance(v, int | float) else "-"

    flown = {r["index"]: r for r in metrics.get("parts", [])}
    rows = "".join(
        f"<tr><td>{p.index}</td><td>{len(p.drawing.strokes)}</td><td>{f(p.flight_s, 1 / 60)}</td>"
        f"<td>{f(pp.battery.share(p.flight_s), 100, '{:.0f}')} %</td>"
        f"<td>{html.escape(str(flown.get(p.index, {}).get('status', 'not flown')))}</td>"
        f"<td>{f(flown.get(p.index, {}).get('coverage'), 100)} %</td>"
        f"<td>{f(flown.get(p.index, {}).get('spatial_error_mean_m'), 1e3, '{:.2f}')}</td></tr>"
        for p in pp.parts
    )
    joins = "".join(
        f"<tr><td>{k + 2}</td><td>({f(j['xy_m'][0], 1e3)}, {f(j['xy_m'][1], 1e3)})</td>"
        f"<td>{f(j.get('coverage'), 100)} %</td><td>{f(j.get('stray_ink_m'), 1e3)}</td>"
        f"<td>{f(j.get('gap_m'), 1e3)}</td></tr>"
        for k, j in enumerate(metrics.get("joins", []))
    )
    b = pp.battery
    return (
        f"<p>The drawing needs {len(pp.parts)} batteries: {b.time_to_low_s / 60:.1f} min each to "
        f"{b.low_V:g} V, flown to at most {b.budget_s / 60:.1f} min ({b.reserve * 100:.0f} % kept "
        "in reserve). Each part takes off from the parking spot, draws, and lands there for a fresh "
        "battery; the next resumes where it stopped.</p>"
        "<table><tr><th>part</th><th>strokes</th><th>flight (min)</th><th>battery used</th>"
        "<th>status</th><th>coverage</th><th>ink to strokes, mean (mm)</th></tr>"
        f"{rows}</table>"
        "<p>Joins: the ink within 10 mm of where each part resumes.</p>"
        "<table><tr><th>part</th><th>join (mm)</th><th>coverage</th><th>stray ink (mm)</th>"
        f"<th>longest gap (mm)</th></tr>{joins}</table>"
    )
