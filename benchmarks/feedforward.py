"""The thrust feed-forward identify writes, on drones the client does not know (not run in CI).

    python benchmarks/feedforward.py DRAWN [--drones thrust-10%,thrust+10%,...] [--out DIR]

DRAWN is a ``magnasketch draw`` output made with the nominal configuration. For each drone of
benchmarks/refine_drones.py (flown in simulated time, in this process): ``identify`` on it (the
weighed mass given), then draw's nominal setpoints flown twice on the same seed, once with the
nominal configuration and once with the identified drone.toml, which differs for the flight in
what it writes to the drone before take-off (``ctrlMel.mass``, ``ctrlMel.massThrust``). No
re-drawing and no refine: this isolates what the corrected feed-forward does for the contact.
Printed per flight: the true ink aligned (mean / p95 mm, coverage %, stray ink % of the ink
length) and the contact check read from the estimate (refine/contact.py).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from refine_drones import DRONES, hidden_config  # noqa: E402


def main() -> None:
    from magnasketch.board import BoardPose
    from magnasketch.config import load_config
    from magnasketch.flight.run import fly, make_backend
    from magnasketch.identify.run import identify
    from magnasketch.refine import read_draw_output
    from magnasketch.refine.contact import check_flight

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("drawn", type=Path)
    ap.add_argument("--drones", default="thrust-10%,thrust+10%,mass+10%,mass-10%,all at once")
    ap.add_argument("--out", type=Path, default=Path("out/bench-feedforward"))
    a = ap.parse_args()
    d = read_draw_output(a.drawn)
    start = (float(d.setpoints.pos[0, 0]), float(d.setpoints.pos[0, 1]))
    print("| drone | written | nominal config: mean / p95 mm, cov %, stray % | contact | "
          "drone.toml | contact |\n|---|---|---|---|---|---|")  # fmt: skip
    for name in a.drones.split(","):
        hidden = hidden_config(DRONES[name], name)
        work = a.out / name.replace(" ", "_")
        toml = work / "drone.toml"
        b = make_backend("sim://", hidden, BoardPose(), seed=7, start_xy=start)
        identify(b, load_config(), toml, work / "identify", mass_kg=hidden.model.mass_kg,
                 echo=lambda s: None)  # fmt: skip
        ident = load_config(None, toml)
        cells = []
        for tag, cfg in (("nominal", load_config()), ("identified", ident)):
            out = work / f"fly-{tag}"
            fly(d.setpoints, make_backend("sim://", hidden, BoardPose(), seed=1, start_xy=start),
                cfg, out, strokes=d.strokes)  # fmt: skip
            c = check_flight(out, d.setpoints, a.drawn / "reference.csv", cfg)
            m = json.loads((out / "metrics.json").read_text())
            stray = 100 * m["aligned_stray_ink_m"] / m["ink_length_m"]
            cells += [f"{m['aligned_spatial_error_mean_m'] * 1e3:.2f} / "
                      f"{m['aligned_spatial_error_p95_m'] * 1e3:.2f}, "
                      f"{m['aligned_coverage'] * 100:.1f}, {stray:.1f}",
                      c.line() if c else "-"]  # fmt: skip
        wrote = f"massThrust {ident.flight.mellinger_mass_thrust:.0f}" if (
            ident.flight.mellinger_mass_thrust) else "mass only"  # fmt: skip
        print(f"| {name} | {wrote} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
