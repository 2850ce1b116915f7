"""Setpoint pacing over UDP: the flight sequence's deadline-paced timer vs naive sleeps vs a busy loop.

Starts ``magnasketch sim-server`` in a subprocess, then streams 10 s of
full-state setpoints at 100 Hz through stock cflib three ways, side by side in one run:
- ``sequence``: the real FlightSequence flying a 10 s figure-8 (deadline-paced, no busy wait),
- ``sleep(dt)``: ``time.sleep(0.01)`` after each send (drifts: every overrun adds up),
- ``busy``: spinning on the clock until each deadline (what the paper's script did; burns a core).
Prints median / p99 / max interval, the total drift over the stream and the CPU time used.

Run: .venv/bin/python benchmarks/flight_pacing.py
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flight"))
from helpers import fast_config, figure8  # noqa: E402

from magnasketch.flight.crazyflie import CflibBackend  # noqa: E402
from magnasketch.flight.pacing import pacing_stats  # noqa: E402
from magnasketch.flight.sequence import FlightSequence  # noqa: E402

DT, SECONDS = 0.01, 10.0


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stream(backend: CflibBackend, how: str) -> tuple[np.ndarray, float]:
    n = int(SECONDS / DT)
    times = []
    cpu0 = time.process_time()
    t0 = time.monotonic()
    for k in range(n):
        backend.send_full_state(np.array([0, 0, 0.3]), np.zeros(3), np.zeros(3),
                                np.array([0, 0, 0, 1.0]), np.zeros(3))  # fmt: skip
        times.append(time.monotonic())
        if how == "sleep":
            time.sleep(DT)
        else:
            deadline = t0 + (k + 1) * DT
            while time.monotonic() < deadline:
                pass
    return np.array(times), time.process_time() - cpu0


def main() -> None:
    port = _free_port()
    exe = str(Path(sys.executable).with_name("magnasketch"))
    srv = subprocess.Popen([exe, "sim-server", "--port", str(port)],
                           stderr=subprocess.PIPE, text=True)  # fmt: skip
    rows = []
    try:
        srv.stderr.readline()
        cfg = fast_config()
        uri = f"udp://127.0.0.1:{port}"
        for prio in (0, 10):
            c = fast_config(realtime_priority=prio)
            with TemporaryDirectory() as tmp:
                b = CflibBackend(uri, c)
                seq = FlightSequence(b, figure8(duration_s=SECONDS, a_m=0.1), c, Path(tmp) / "l")
                cpu0 = time.process_time()
                r = seq.run()
                cpu = time.process_time() - cpu0
                t = np.array(seq._send_times)[int(round(c.flight.hold_s / DT)) :]
                rows.append(("sequence" if prio == 0 else "seq+rt10", t, cpu, r.status))
        for how in ("sleep", "busy"):
            b = CflibBackend(uri, cfg)
            b.connect()
            try:
                t, cpu = _stream(b, how)
            finally:
                b.close()
            rows.append((f"{'sleep(dt)' if how == 'sleep' else 'busy'}", t, cpu, "-"))
    finally:
        srv.send_signal(signal.SIGINT)
        srv.wait(timeout=10)
    print(f"{SECONDS:g} s stream at {1 / DT:g} Hz over udp://127.0.0.1 (stock cflib), one run:")
    print(f"{'method':<10} {'n':>5} {'median ms':>10} {'p99 ms':>8} {'max ms':>8} "
          f"{'drift ms':>9} {'cpu s':>6}")  # fmt: skip
    for name, t, cpu, _status in rows:
        s = pacing_stats(t)
        drift = ((t[-1] - t[0]) - (len(t) - 1) * DT) * 1000
        print(f"{name:<10} {s.n:>5} {s.median_ms:>10.3f} {s.p99_ms:>8.3f} {s.max_ms:>8.3f} "
              f"{drift:>9.1f} {cpu:>6.2f}")  # fmt: skip
    busy_cpu, seq_cpu = rows[3][2], rows[0][2]
    print(
        f"cpu ratio busy / sequence: {busy_cpu / max(seq_cpu, 1e-3):.1f}x (the sequence's cpu "
        "includes take-off and landing); rt10 = SCHED_FIFO priority 10 (flight.realtime_priority)"
    )
    print(
        f"load average during the run: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
        f"sequence flights ended: {rows[0][3]}, {rows[1][3]}"
    )


if __name__ == "__main__":
    main()
