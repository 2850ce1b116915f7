"""The server's record of every command it received, for tests and post-flight checks."""

from __future__ import annotations

import json
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

from magnasketch.fileio import atomic_write_text

MOTORS_OFF = ("stop", "hl_stop", "emergency_stop", "rpyt_zero")
"""Commands that cut the motors: never allowed while airborne."""


@dataclass(frozen=True)
class Received:
    """One command: simulated time (s), kind, decoded arguments, and whether the drone was flying."""

    t_s: float
    kind: str
    args: tuple
    airborne: bool


class CommandRecord:
    """Thread-safe append-only list of :class:`Received`."""

    def __init__(self) -> None:
        self._items: list[Received] = []
        self._lock = threading.Lock()

    def add(self, item: Received) -> None:
        """Append one command."""
        with self._lock:
            self._items.append(item)

    def items(self, kind: str | None = None) -> list[Received]:
        """All commands, or those of one kind."""
        with self._lock:
            return [i for i in self._items if kind is None or i.kind == kind]

    def count(self, kind: str) -> int:
        """How many commands of ``kind`` arrived."""
        return len(self.items(kind))

    def motors_off_in_air(self) -> list[Received]:
        """Motors-off commands received while airborne (must be empty)."""
        return [i for i in self.items() if i.kind in MOTORS_OFF and i.airborne]

    def kinds(self) -> list[str]:
        """The kinds in order of arrival, consecutive repeats collapsed."""
        out: list[str] = []
        for i in self.items():
            if not out or out[-1] != i.kind:
                out.append(i.kind)
        return out

    def save(self, path: str | Path) -> None:
        """Write the record as JSON lines, atomically."""
        lines = [json.dumps(asdict(i)) for i in self.items()]
        atomic_write_text(path, "\n".join(lines) + ("\n" if lines else ""))
