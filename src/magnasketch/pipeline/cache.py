"""The stage cache of a ``draw`` output folder: a key per stage, hashed from the stage's inputs.

The keys live in ``.stages.json`` in the output folder; a stage whose key is unchanged and whose
files are all present is reused instead of redone.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from magnasketch.errors import UserError
from magnasketch.fileio import atomic_write_text

CACHE = ".stages.json"


def stage_key(*parts: Any) -> str:
    """A short hash of ``parts``: bytes as they are, anything else as sorted-key JSON."""
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, bytes):
            h.update(p)
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def input_fingerprint(spec: str) -> Any:
    """What identifies an input: a file's bytes, or the spec string itself."""
    p = Path(spec)
    if ":" not in spec.split("/")[0] or p.exists():
        if not p.is_file():
            raise UserError(
                f"input {spec} not found: give an SVG, PNG/JPEG or CSV path, text:... or shape:..."
            )
        return p.read_bytes()
    return spec


@dataclass
class StageCache:
    """Per-stage keys stored in the output folder."""

    folder: Path
    keys: dict[str, str] = field(default_factory=dict)

    @classmethod
    def load(cls, folder: Path) -> StageCache:
        """The keys stored in ``folder`` (none if the cache file is missing or unreadable)."""
        f = folder / CACHE
        try:
            keys = json.loads(f.read_text()) if f.is_file() else {}
        except (OSError, json.JSONDecodeError):
            keys = {}
        return cls(folder, keys if isinstance(keys, dict) else {})

    def fresh(self, stage: str, key: str, *files: str) -> bool:
        """True if ``stage`` was stored with ``key`` and every one of its ``files`` exists."""
        return self.keys.get(stage) == key and all((self.folder / f).is_file() for f in files)

    def store(self, stage: str, key: str) -> None:
        """Record ``stage``'s key and write the cache file."""
        self.keys[stage] = key
        atomic_write_text(self.folder / CACHE, json.dumps(self.keys, indent=1))

    def drop(self, stage: str) -> None:
        """Forget ``stage``'s key and write the cache file (its files are about to change)."""
        self.keys.pop(stage, None)
        atomic_write_text(self.folder / CACHE, json.dumps(self.keys, indent=1))
