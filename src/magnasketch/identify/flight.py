"""Flying the identification manoeuvre: the one flight sequence, with what the fits need logged.

The manoeuvre is a :class:`Trajectory` flown by :class:`FlightSequence` as any drawing is: the
same checks before take-off (every commanded point inside the flight volume, the estimator, the
battery, the supervisor), the same streamed take-off, lift and high-level landing, the same
in-flight monitor (volume, battery, position fix: a fault lifts and lands), Ctrl-C lands, a lost
link is reported with a best-effort landing, no motors-off in the air. Its log (``log.csv``) is
written and flushed row by row as it flies.

On a cflib link the fits need the motor commands at the position's rate: :class:`IdentifyCflib`
logs them at 100 Hz beside the attitude (the normal flight logs them at 10 Hz), and measures how
much later (firmware time) that block is sampled than the position/velocity block
(:attr:`IdentifyCflib.block_lag_s`). The radio's budget is unchanged (the same 420 packets/s with
a virtual drone's ground truth).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from magnasketch.config import Config
from magnasketch.flight.backend import Backend, Telemetry
from magnasketch.flight.crazyflie import CflibBackend
from magnasketch.flight.result import FlightResult
from magnasketch.flight.sequence import FlightSequence
from magnasketch.flightlog import FlightLogWriter
from magnasketch.identify.manoeuvre import Manoeuvre
from magnasketch.identify.result import READ_PARAMS

IDENTIFY_BLOCKS: list[tuple[int, list[str]]] = [
    (10, [f"stateEstimate.{a}" for a in ("x", "y", "z", "vx", "vy", "vz")]),
    (10, [*(f"stateEstimate.{a}" for a in ("qx", "qy", "qz", "qw")),
          *(f"motor.m{i}" for i in (1, 2, 3, 4))]),
    (100, [*(f"kalman.var{a}" for a in "XYZ"), "pm.vbat"]),
]  # fmt: skip
"""(period ms, variables) per log block: 24, 24 and 16 bytes (motor.m* are uint16)."""


class IdentifyCflib(CflibBackend):
    """:class:`CflibBackend` logging the motors at 100 Hz in the attitude's block."""

    log_blocks = IDENTIFY_BLOCKS

    def __init__(self, uri: str, cfg: Config, board: Any = None) -> None:
        super().__init__(uri, cfg, board)
        self._block_ts: dict[int, int] = {}
        self._lag_sum = 0.0
        self._lag_n = 0

    @property
    def block_lag_s(self) -> float:
        """Mean (over the telemetry read) of how much later, in firmware time, the motors' block
        was sampled than the position/velocity block (s)."""
        return self._lag_sum / self._lag_n if self._lag_n else 0.0

    def _on_log(self, ts: int, data: dict[str, float], lc: Any) -> None:
        super()._on_log(ts, data, lc)
        key = 0 if "stateEstimate.x" in data else 1 if "motor.m1" in data else -1
        if key >= 0:
            with self._lock:
                self._block_ts[key] = ts

    def telemetry(self) -> Telemetry | None:
        """As :meth:`CflibBackend.telemetry`; also notes the two blocks' time difference."""
        with self._lock:
            a, b = self._block_ts.get(0), self._block_ts.get(1)
        if a is not None and b is not None:
            lag = ((b - a + 0x800000) & 0xFFFFFF) - 0x800000  # 24-bit firmware ms, signed
            if abs(lag) < 100:
                self._lag_sum += lag / 1000.0
                self._lag_n += 1
        return super().telemetry()


class ParamReader:
    """A backend as it is, that also reads :data:`READ_PARAMS` once connected
    (:attr:`found`)."""

    def __init__(self, inner: Backend) -> None:
        self._inner = inner
        self.found: dict[str, float | None] = {}

    def connect(self) -> None:
        """Connect the backend, then read the parameters."""
        self._inner.connect()
        self.found = {n: self._inner.get_param(n) for n in READ_PARAMS}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def make_identify_backend(uri: str, cfg: Config, board: Any, *, seed: int = 0,
                          start_xy: tuple[float, float] = (0.0, 0.0)) -> Backend:  # fmt: skip
    """``sim://`` (the built-in virtual drone flying ``cfg``), else :class:`IdentifyCflib`."""
    if uri.startswith("sim://"):
        from magnasketch.flight.run import make_backend

        return make_backend(uri, cfg, board, seed=seed, start_xy=start_xy)
    return IdentifyCflib(uri, cfg, board)


def fly_manoeuvre(backend: Backend, man: Manoeuvre, cfg: Config, run_dir: Path, controller: str,
                  on_event: Any = None) -> tuple[FlightResult, dict[str, float | None]]:  # fmt: skip
    """Fly ``man`` and write ``run_dir``/log.csv and flight.json. Ctrl-C (SIGINT) in the air makes
    the drone lift and land. Returns how the flight ended and the drone's parameters as read
    before take-off (those the flight checks and :data:`READ_PARAMS`)."""
    from magnasketch.flight.run import run_with_ctrl_c

    run_dir.mkdir(parents=True, exist_ok=True)
    reader = ParamReader(backend)
    # in simulated time nothing waits on the disk: write the log on this thread (flushed row by
    # row all the same); a real link keeps the flight's log thread
    writer = FlightLogWriter(run_dir / "log.csv") if getattr(backend, "name", "") == "sim" else None
    seq = FlightSequence(reader, man.traj, cfg, run_dir / "log.csv", controller=controller,  # type: ignore[arg-type]
                         on_event=on_event, log_writer=writer)  # fmt: skip
    result = run_with_ctrl_c(seq, run_dir)
    found = {**seq._params.found, **reader.found}  # noqa: SLF001 - the flight's own reading
    return result, found
