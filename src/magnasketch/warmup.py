"""Compile the numba kernels ahead of the first real run: ``python -m magnasketch.warmup [part]``.

The kernels are ``@njit(cache=True)``: compiled on first use and stored in ``__pycache__`` beside
their source (or in ``NUMBA_CACHE_DIR``), so every later process only loads them. ``make`` runs the
two parts at once, one per core, right after installing (the Makefile's stamp target), so that the
first ``make demo`` or ``make test`` does not wait about a minute for the compiler:

- ``flight``: a tiny drawing through every stage of ``draw`` (strokes, plan, the default MPC, the
  setpoint learning and the simulated flight with the Mellinger controller, ink, report);
- ``other``: the stroke ordering, the PID controller's simulated hover and the hover-linearised
  MPC.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time


def warm_flight() -> None:
    """Draw a 2 cm circle in the simulator (one learning flight) into a temporary folder."""
    from magnasketch.config import load_config, override
    from magnasketch.pipeline import run_draw

    cfg = override(load_config(), {"flight": {"compensation_iterations": 1}})
    with tempfile.TemporaryDirectory() as tmp:
        run_draw("shape:circle:r=0.02", tmp, cfg, say=lambda s: None)


def warm_other() -> None:
    """Order a few strokes; hover the PID-controlled vehicle for 1 s; track a short line with the
    hover MPC."""
    import numpy as np

    from magnasketch.config import load_config
    from magnasketch.drawing import Drawing
    from magnasketch.drawing.ordering import order_strokes
    from magnasketch.mpc.tracker import track
    from magnasketch.planning.planner import plan
    from magnasketch.sim.vehicle import VirtualCrazyflie

    rng = np.random.default_rng(0)
    order_strokes([rng.random((3, 2)) for _ in range(12)])
    cfg = load_config()
    cf = VirtualCrazyflie(cfg, controller="pid")
    cf.hl_takeoff(0.3, 1.0)
    for _ in range(100):
        cf.setpoint_position(0.0, 0.0, 0.3, 0.0)
        cf.advance(0.01)
        cf.estimate()
    line = Drawing(strokes=(np.array([[0.0, 0.0], [0.02, 0.0]]),))
    ref = plan(line, cfg).reference
    hover = dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, linearization="hover"))
    track(ref, hover)


PARTS = {"flight": warm_flight, "other": warm_other}


def main(argv: list[str]) -> None:
    """Run the named parts (all without arguments) and say how long each took (s)."""
    for name in argv or list(PARTS):
        t0 = time.perf_counter()
        PARTS[name]()
        print(f"numba kernels compiled and cached ({name}): {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
