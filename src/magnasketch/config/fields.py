"""A dataclass field with a unit and a one-line description, shown by `magnasketch config show`."""

from __future__ import annotations

import dataclasses
from typing import Any


def fld(default: Any, unit: str = "", doc: str = "") -> Any:
    """A frozen-dataclass field carrying ``unit`` and ``doc`` metadata (tuples are fine defaults)."""
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc})
