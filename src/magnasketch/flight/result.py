"""How a flight ended: :class:`FlightResult`, filled in by the flight sequence as it flies."""

from __future__ import annotations

from dataclasses import dataclass, field

from magnasketch.flight.pacing import PacingStats
from magnasketch.flight.safety import FlightPlan


@dataclass
class FlightResult:
    """How a flight ended. status: 'landed' (completed), 'aborted' (landed early, or never took
    off), 'link_lost'."""

    status: str
    reason: str = ""
    plan: FlightPlan | None = None
    pacing: PacingStats | None = None
    rows: int = 0
    skipped_setpoints: int = 0
    took_off: bool = False
    events: list[tuple[float, str]] = field(default_factory=list)
    log_packets_dropped: int = 0
    params: list[str] = field(default_factory=list)
