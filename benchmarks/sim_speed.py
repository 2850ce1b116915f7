"""Simulator speed and memory: a 15 s flight with 1 kHz physics, and a 10-minute flight.

Prints the real-time factor (simulated seconds per wall-clock second) for the bare vehicle loop
(PID and Mellinger) and for the whole paper sequence with logging, and the resident memory before
and after 10 simulated minutes of hovering (it must stay flat). Same as ``magnasketch bench sim``.

    .venv/bin/python benchmarks/sim_speed.py
"""

from __future__ import annotations

from magnasketch.config import load_config
from magnasketch.simspeed import report

if __name__ == "__main__":
    report(load_config())
