"""The Mellinger height gain against the loop's lag: does the stylus stay on the board? (not in CI)

    python benchmarks/z_gain.py DRAWN [--kp 1.25,0.7,0.5,0.35] [--seeds 1,2]

DRAWN is a ``magnasketch draw`` output made with the nominal configuration. Its setpoints are
flown in simulated time on two drones, the nominal one and one with an estimate 20 ms old and
motors twice as slow (30 ms), each with the drone's ``ctrlMel.kp_z`` set to every value of
``--kp`` (the other z gains stock). Printed: the true ink, aligned (mean / p95 mm, coverage %,
stray ink % of the ink length), per seed. The rule in magnasketch/identify/zgains.py comes from
this table (docs/identify.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    from magnasketch.board import BoardPose
    from magnasketch.config import load_config, override
    from magnasketch.flight.run import fly, make_backend
    from magnasketch.refine import read_draw_output

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("drawn", type=Path)
    ap.add_argument("--kp", default="1.25,0.7,0.5,0.35")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--out", type=Path, default=Path("out/bench-z-gain"))
    a = ap.parse_args()
    d = read_draw_output(a.drawn)
    start = (float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1]))
    nominal = load_config()
    drones = {"nominal": {}, "estimate 20 ms + motors 30 ms": {"estimate_delay_s": 0.02,
                                                               "motor_tau_s": 0.03}}  # fmt: skip
    print("| drone | kp_z | per seed: mean / p95 mm, coverage %, stray % |\n|---|---|---|")
    for name, sim in drones.items():
        for kp in (float(v) for v in a.kp.split(",")):
            z = list(nominal.sim.mel_pos_z)
            z[0] = kp
            hidden = override(nominal, {"sim": {**sim, "mel_pos_z": z}})
            cells = []
            for seed in (int(s) for s in a.seeds.split(",")):
                out = a.out / f"{name.replace(' ', '_')}_{kp}_{seed}"
                fly(d.setpoints, make_backend("sim://", hidden, BoardPose(), seed=seed,
                                              start_xy=start), nominal, out, strokes=d.strokes)  # fmt: skip
                m = json.loads((out / "metrics.json").read_text())
                cells.append(f"{m['aligned_spatial_error_mean_m'] * 1e3:.2f} / "
                             f"{m['aligned_spatial_error_p95_m'] * 1e3:.2f}, "
                             f"{m['aligned_coverage'] * 100:.1f}, "
                             f"{100 * m['aligned_stray_ink_m'] / m['ink_length_m']:.1f}")  # fmt: skip
            print(f"| {name} | {kp:g} | {' ; '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
