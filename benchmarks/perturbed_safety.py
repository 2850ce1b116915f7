"""The flight sequence on a drone it does not know: propellers 10 % weaker, airframe 10 % heavier,
firmware that requires arming; the flight's config (ctrlMel.mass, thresholds) stays nominal.

    .venv/bin/python benchmarks/perturbed_safety.py

Prints, per onboard controller, how the flight ended and whether it armed, flew every phase,
landed and disarmed without a crash.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flight"))
from helpers import figure8, phases  # noqa: E402

from magnasketch.config import load_config, override  # noqa: E402
from magnasketch.flight.sequence import FlightSequence  # noqa: E402
from magnasketch.flight.simbackend import SimBackend  # noqa: E402
from magnasketch.flightlog import read_flight_log  # noqa: E402
from magnasketch.sim.vehicle import VirtualCrazyflie  # noqa: E402

base = load_config()
poly = tuple(0.9 * c for c in base.sim.motor_thrust_poly_N)
for ctrl in ("mellinger", "pid"):
    cfg = override(base, {"flight": {"controller": ctrl}, "sim": {"motors_require_arming": True}}, "t")
    # the drone's propellers 10 % weaker and 10 % heavier; the flight's config (ctrlMel.mass, learning) is nominal
    drone = override(cfg, {"sim": {"motor_thrust_poly_N": list(poly)}, "model": {"airframe_mass_kg": 1.1 * base.model.airframe_mass_kg}}, "t")
    v = VirtualCrazyflie(drone, seed=0, controller="pid", start_xy=(-0.1, -0.05))
    r = FlightSequence(SimBackend(v), figure8(), cfg, "/tmp/p.csv").run()
    log = read_flight_log("/tmp/p.csv")
    print(f"{ctrl:9s} {r.status} took_off={r.took_off} vehicle={v.status!r} max z {np.nanmax(log.col('true_z')):.3f} motors now {v.motors().max():.2f} events {[e for _, e in r.events if 'armed' in e]} phases {phases(log)}")
