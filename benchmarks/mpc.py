"""MPC solver benchmark: `python benchmarks/mpc.py [REFERENCE.csv]` (same as `magnasketch bench mpc`)."""

import sys

from magnasketch.cli import main

sys.argv = ["magnasketch", "bench", "mpc", *sys.argv[1:]]
main()
