"""Planning: ordered strokes to a timed reference with pen lifts.

``plan_reference(drawing, cfg)`` returns the :class:`~magnasketch.reference.Reference`;
``plan(...)`` also returns the summary and each segment's time span.
"""

from magnasketch.planning.checks import PROFILES
from magnasketch.planning.planner import Plan, plan, plan_reference
from magnasketch.planning.summary import PlanSummary, summarize

__all__ = ["PROFILES", "Plan", "PlanSummary", "plan", "plan_reference", "summarize"]
