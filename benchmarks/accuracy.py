"""Drawing accuracy in the simulator, side by side in one run (issue: "an order of magnitude better").

    python benchmarks/accuracy.py [--seeds 5] [--drawings figure8,circle,cloud,cat,text:hi]
        [--robust circle,text:hi] [--speed 0.1] [--config my.toml] [--ours-only] [--online]

For each drawing and method (the paper's HL baseline, the paper's MPC with magnet dynamics streamed to
the stock PID, and our default pipeline), Lighthouse noise on, it prints every metric as mean +- SD
over seeds and the paper/ours ratio; then a robustness sweep of our pipeline with the real drone
differing from the model (magnet pull and friction +-50 %, mass +10 %, rotor drag x2, propeller
thrust -10 %, the estimate 15 ms older, motors twice as slow, board height +-3 mm, 20 ms radio
latency, 5 % setpoint loss) while the setpoints are still learned on the nominal model. The
paper's methods fly on the firmware the paper flew (no PID reset at the hand-over), ours on the
current one. ``--online`` adds,
for each case, the same flight with the online MPC (:mod:`magnasketch.flight.online`) correcting
the learned setpoints from the streamed estimate, side by side.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from magnasketch.compensation import flight_setpoints
from magnasketch.config import load_config, preset
from magnasketch.drawing import load_drawing
from magnasketch.flight.online import OnlineCorrection
from magnasketch.mpc.tracker import track
from magnasketch.paper.comparison import (
    drawing_spec,
    fly_ours,
    inking_time_s,
    method_config,
)
from magnasketch.paper.comparison_report import firmware
from magnasketch.paper.fly import fly_paper, on_paper_firmware
from magnasketch.planning.planner import plan

TARGETS = "targets: spatial mean <= 2 mm, p95 <= 5 mm; temporal x, y <= 5 mm; coverage >= 98 %; stray <= 1 %"


def metrics_row(m: dict, log_path: Path | None = None) -> dict[str, float]:
    te = m.get("temporal_error_mean_m") or {}
    ink = float(m.get("ink_length_m") or np.nan)
    return {
        "tx_mm": 1e3 * float(te.get("x", np.nan)),
        "ty_mm": 1e3 * float(te.get("y", np.nan)),
        "sp_mean_mm": 1e3 * float(m.get("spatial_error_mean_m", np.nan)),
        "sp_p95_mm": 1e3 * float(m.get("spatial_error_p95_m", np.nan)),
        "coverage_pct": 100 * float(m.get("coverage", np.nan)),
        "stray_pct": 100 * float(m.get("stray_ink_m", np.nan)) / ink if ink > 0 else np.nan,
        "ink_s": inking_time_s(log_path) if log_path is not None else np.nan,
        "al_mean_mm": 1e3 * float(m.get("aligned_spatial_error_mean_m") or np.nan),
        "al_cov_pct": 100 * float(m.get("aligned_coverage") or np.nan),
        "shift_mm": 1e3 * float(np.hypot(*(m.get("placement_offset_m") or {"x": np.nan, "y": np.nan}).values())),
    }


def fmt(vals: list[dict[str, float]], key: str) -> str:
    v = np.array([r[key] for r in vals])
    return f"{np.nanmean(v):7.2f} +-{np.nanstd(v):5.2f}"


_OURS: dict[tuple[str, object], tuple] = {}


def ours_prepared(name: str, cfg):  # type: ignore[no-untyped-def]
    """(config on the paper's board, drawing, reference, learned setpoints, learning report) for
    ``name``; learned once per run (the robustness sweep reuses the setpoints of the main table)."""
    key = (name, cfg)
    if key not in _OURS:
        board_cfg = dataclasses.replace(cfg, board=preset("paper").board)
        drawing = load_drawing(drawing_spec(name), board_cfg)
        ref = plan(drawing, board_cfg).reference
        traj, _ = track(ref, board_cfg)
        _OURS[key] = (board_cfg, drawing, ref, *flight_setpoints(traj, ref, board_cfg))
    return _OURS[key]


def run_drawing(
    name: str,
    cfg,
    seeds: int,
    tmp: Path,
    methods: tuple[str, ...] = ("hl", "paper mpc+pid", "ours"),
) -> dict[str, list[dict[str, float]]]:  # type: ignore[no-untyped-def]
    board_cfg, drawing, ref, sp, _ = ours_prepared(name, cfg)
    strokes = list(drawing.strokes)
    out: dict[str, list[dict[str, float]]] = {m: [] for m in methods}
    pcfg = method_config("mpc-magnet", board_cfg, name, drawing.pen_down_m)
    pref = plan(drawing, pcfg).reference
    ptraj, _ = track(pref, pcfg)
    times = {
        "paper": float((pref.pen > 0.5).sum()) * pref.dt,
        "ours": float((ref.pen > 0.5).sum()) * ref.dt,
    }
    paper_fw = on_paper_firmware(board_cfg)  # the paper's methods on the firmware it flew
    for seed in range(seeds):
        d = tmp / f"{name}-{seed}"
        if "hl" in out:
            res = fly_paper(paper_fw, pref, d / "hl", seed=seed, strokes=strokes)
            out["hl"].append(metrics_row(res.metrics, res.log_path))
        if "paper mpc+pid" in out:
            res = fly_paper(paper_fw, ptraj, d / "ll", seed=seed, strokes=strokes)
            out["paper mpc+pid"].append(metrics_row(res.metrics, res.log_path))
        m, log_path, _ = fly_ours(sp, strokes, board_cfg, d / "ours", seed)
        out["ours"].append(metrics_row(m, log_path))
    out["_times"] = [times]  # type: ignore[list-item]
    return out


def robustness(name: str, cfg, seeds: int, tmp: Path, online: bool = False) -> None:  # type: ignore[no-untyped-def]
    board_cfg, drawing, _, sp, report = ours_prepared(name, cfg)  # learned on the nominal model
    if online and (report is None or report.fir is None):
        raise SystemExit(
            "--online needs compensated setpoints ([flight] setpoints = 'compensated')"
        )
    strokes = list(drawing.strokes)
    m, sim = board_cfg.model, board_cfg.sim
    cases = [("nominal", board_cfg, {})]
    for label, field, f in (("magnet", "magnet_pull_N", 0.5), ("magnet", "magnet_pull_N", 1.5),
                            ("friction", "friction_mu", 0.5), ("friction", "friction_mu", 1.5)):  # fmt: skip
        truth = dataclasses.replace(m, **{field: f * getattr(m, field)})
        cases.append((f"{label} {100 * (f - 1):+.0f} %", board_cfg, {"truth": truth}))
    for label, field, f in (("airframe mass", "airframe_mass_kg", 1.1),
                            ("rotor drag", "rotor_drag_kg_per_rad", 2.0)):  # fmt: skip
        truth = dataclasses.replace(m, **{field: f * getattr(m, field)})
        cases.append((f"{label} {'x2' if f == 2.0 else f'{100 * (f - 1):+.0f} %'}", board_cfg,
                      {"truth": truth}))  # fmt: skip

    def sim_case(**kw: object):  # type: ignore[no-untyped-def]
        return dataclasses.replace(board_cfg, sim=dataclasses.replace(sim, **kw))

    cases += [
        ("thrust -10 %", sim_case(motor_thrust_poly_N=tuple(0.9 * c for c in sim.motor_thrust_poly_N)), {}),
        ("estimate +15 ms", sim_case(estimate_delay_s=sim.estimate_delay_s + 0.015), {}),
        ("motors x2 slower", sim_case(motor_tau_s=2 * sim.motor_tau_s), {}),
        ("board -3 mm", board_cfg, {"board_offset_m": -0.003}),
        ("board +3 mm", board_cfg, {"board_offset_m": 0.003}),
        ("latency 20 ms", sim_case(radio_latency_s=0.02), {}),
        ("loss 5 %", sim_case(radio_loss=0.05), {}),
    ]  # fmt: skip
    print(f"\nrobustness of ours on {name} ({seeds} seeds; setpoints learned on the nominal model)")
    print(
        f"{'case':24s} {'spatial mean':>15s} {'p95':>15s} {'temporal x':>15s} {'temporal y':>15s} {'coverage %':>15s} {'stray %':>15s} {'aligned mean':>15s} {'aligned cov %':>15s}"
    )
    for label, fcfg, vk in cases:
        for mode in ("", "+ online") if online else ("",):
            rows = []
            for s in range(seeds):
                oc = OnlineCorrection(report.nominal_m, report.fir) if mode else None
                run = tmp / f"rob-{name}-{label}-{mode}-{s}"
                rows.append(metrics_row(fly_ours(sp, strokes, fcfg, run, s, vk, online=oc)[0]))
            print(
                f"{(label + ' ' + mode).strip():24s} "
                + " ".join(
                    fmt(rows, k)
                    for k in (
                        "sp_mean_mm",
                        "sp_p95_mm",
                        "tx_mm",
                        "ty_mm",
                        "coverage_pct",
                        "stray_pct",
                        "al_mean_mm",
                        "al_cov_pct",
                    )
                )
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--drawings", default="figure8,circle,cloud,cat,text:hi")
    ap.add_argument(
        "--robust", default="circle,text:hi", help="drawings for the robustness sweep ('' = none)"
    )
    ap.add_argument("--robust-seeds", type=int, default=2)
    ap.add_argument(
        "--speed", type=float, default=None, help="our drawing speed (m/s; default 0.1)"
    )
    ap.add_argument("--config", default=None, help="a TOML of overrides for our pipeline")
    ap.add_argument(
        "--ours-only", action="store_true", help="skip the paper's methods (quicker experiments)"
    )
    ap.add_argument(
        "--online", action="store_true", help="robustness sweep also with the online MPC"
    )
    args = ap.parse_args()
    cfg = load_config(None, args.config)
    methods = ("ours",) if args.ours_only else ("hl", "paper mpc+pid", "ours")
    if args.speed is not None:
        cfg = dataclasses.replace(
            cfg, planning=dataclasses.replace(cfg.planning, speed_mps=args.speed)
        )
    t0 = time.perf_counter()
    print(TARGETS)
    print(
        "(mm and %, mean +- SD over seeds; Lighthouse noise; the paper's methods at its 10 s timing,"
        " on the firmware it flew; inking s: measured in each log, first to last inked sample)"
    )
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for name in [d for d in args.drawings.split(",") if d]:
            res = run_drawing(name, cfg, args.seeds, tmp, methods)
            times = res.pop("_times")[0]  # type: ignore[index]
            print(
                f"\n{name}: planned pen-down time paper {times['paper']:.1f} s, ours {times['ours']:.1f} s"
            )
            print(
                f"{'method':15s} {'firmware':>8s} {'temporal x':>15s} {'temporal y':>15s} {'spatial mean':>15s} {'spatial p95':>15s} {'coverage %':>15s} {'stray %':>15s} {'inking s':>15s} {'aligned mean':>15s} {'aligned cov %':>15s} {'shift':>15s}"
            )
            for method, rows in res.items():
                fw = firmware("ours" if method == "ours" else "paper")
                print(
                    f"{method:15s} {fw:>8s} "
                    + " ".join(
                        fmt(rows, k)
                        for k in (
                            "tx_mm",
                            "ty_mm",
                            "sp_mean_mm",
                            "sp_p95_mm",
                            "coverage_pct",
                            "stray_pct",
                            "ink_s",
                            "al_mean_mm",
                            "al_cov_pct",
                            "shift_mm",
                        )
                    )
                )
            ours = res["ours"]
            for other in [m for m in res if m != "ours"]:
                ratio = {
                    k: np.nanmean([r[k] for r in res[other]]) / np.nanmean([r[k] for r in ours])
                    for k in ("tx_mm", "ty_mm", "sp_mean_mm")
                }
                print(
                    f"  {other} / ours: temporal x {ratio['tx_mm']:.1f}x, y {ratio['ty_mm']:.1f}x, spatial {ratio['sp_mean_mm']:.1f}x"
                )
        for name in [d for d in args.robust.split(",") if d]:
            robustness(name, cfg, args.robust_seeds, tmp, args.online)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
