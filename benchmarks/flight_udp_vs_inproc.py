"""The same figure-8 flown by the same flight sequence two ways, side by side in one run:
in-process (SimBackend, simulated time) and over UDP through stock cflib to ``sim-server``
(CflibBackend, real time), both on the VirtualCrazyflie with a board pose offset and yaw.

Prints the metrics (temporal error from the estimate, spatial error from the logged path), the
ink overlap between the two boards, and how fast each ran.

Run: .venv/bin/python benchmarks/flight_udp_vs_inproc.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
from PIL import Image
from scipy.ndimage import binary_dilation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flight"))
from helpers import fast_config, figure8  # noqa: E402

from magnasketch.board import BoardPose  # noqa: E402
from magnasketch.crtp.server import VirtualCrazyflieServer  # noqa: E402
from magnasketch.flight.crazyflie import CflibBackend  # noqa: E402
from magnasketch.flight.sequence import FlightSequence  # noqa: E402
from magnasketch.flight.simbackend import SimBackend  # noqa: E402
from magnasketch.flightlog import read_flight_log  # noqa: E402
from magnasketch.results.metrics import compute_metrics, strokes_from_trajectory  # noqa: E402
from magnasketch.sim.vehicle import VirtualCrazyflie  # noqa: E402

BOARD = BoardPose((0.3, -0.15, 0.05), math.radians(30))


def main() -> None:
    cfg = fast_config()
    traj = figure8(duration_s=8.0, a_m=0.1)
    strokes = strokes_from_trajectory(traj.pos)
    rows = {}
    with TemporaryDirectory() as tmp:
        d = Path(tmp)
        for how in ("in-process", "udp+cflib"):
            v = VirtualCrazyflie(cfg, seed=7, start_xy=(-0.12, -0.08))
            srv = None
            if how == "in-process":
                backend = SimBackend(v, BOARD)
            else:
                srv = VirtualCrazyflieServer(v, port=0, board=BOARD).start()
                backend = CflibBackend(srv.uri, cfg, BOARD)
            t0 = time.monotonic()
            r = FlightSequence(backend, traj, cfg, d / f"{how}.csv").run()
            wall = time.monotonic() - t0
            if srv is not None:
                srv.stop()
            v.board.render_png(d / f"{how}.png")
            m = compute_metrics(read_flight_log(d / f"{how}.csv"), strokes)
            ink = np.asarray(Image.open(d / f"{how}.png").convert("L")) < 128
            rows[how] = (r, m, wall, float(v.t), ink)
    print("figure-8, 8 s, PID, board at (0.3, -0.15, 0.05) m yaw 30 deg; same seed:")
    print(f"{'backend':<11} {'status':<7} {'temporal x/y mm':>16} {'spatial mean/p95 mm':>20} "
          f"{'coverage':>8} {'wall s':>7} {'sim s':>6}")  # fmt: skip
    for how, (r, m, wall, simt, _) in rows.items():
        te = m["temporal_error_mean_m"]
        print(f"{how:<11} {r.status:<7} {te['x'] * 1000:>7.1f}/{te['y'] * 1000:<8.1f} "
              f"{m['spatial_error_mean_m'] * 1000:>9.1f}/{m['spatial_error_p95_m'] * 1000:<10.1f} "
              f"{m['coverage']:>8.2f} {wall:>7.1f} {simt:>6.1f}")  # fmt: skip
    a, b = rows["in-process"][4], rows["udp+cflib"][4]
    near = (a & binary_dilation(b, iterations=6)).sum() / a.sum()
    print(
        f"ink: in-process pixels within 3 mm of udp ink: {near:.2f}; exact overlap "
        f"{(a & b).sum() / a.sum():.2f}; inked pixels udp / in-process: {b.sum() / a.sum():.2f}"
    )
    r_udp = rows["udp+cflib"][0]
    if r_udp.pacing:
        print(f"udp {r_udp.pacing.line()}")
    print(f"in-process speed: {rows['in-process'][3] / rows['in-process'][2]:.1f}x real time")


if __name__ == "__main__":
    main()
