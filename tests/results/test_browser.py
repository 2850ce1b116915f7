"""The report in a real headless chromium: it loads offline without console errors, and the
embedded 3D replay renders the board and drone with WebGL."""

from __future__ import annotations

import base64
import io
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from magnasketch.results.report import write_report

from . import synth
from .cdp import Browser

BOARD_RGB = np.array([0xF4, 0xF4, 0xEC])  # the replay's board colour (lit, so roughly)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("browser")
    ref, traj = synth.synthetic_reference_and_trajectory()
    Image.fromarray(np.full((30, 40, 3), 230, np.uint8)).save(tmp / "ink.png")
    return write_report(
        tmp / "out",
        drawing=synth.drawing(),
        reference=ref,
        trajectory=traj,
        log=synth.synthetic_log(tmp),
        metrics={"coverage": 0.9},
        ink_png=tmp / "ink.png",
        title="browser test",
    )


def _shot(b: Browser, clip: dict) -> np.ndarray:
    r = b.call("Page.captureScreenshot", {"format": "png", "clip": {**clip, "scale": 1}})
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(r["data"]))).convert("RGB"))


def test_report_loads_without_errors_and_replay_renders(chromium_exe: str, report: Path) -> None:
    b = Browser(chromium_exe, width=1280, height=900)
    try:
        for domain in ("Runtime", "Log", "Page", "Network"):
            b.call(f"{domain}.enable")
        b.call("Page.navigate", {"url": report.as_uri()})
        b.wait_for("document.readyState === 'complete'")
        assert b.evaluate("document.querySelectorAll('section').length") == 5
        assert b.evaluate("[...document.images].every(i => i.complete && i.naturalWidth > 0)")
        frame = "document.getElementById('replay-frame').contentWindow"
        b.wait_for(f"{frame}.magnasketchReplayReady === true")
        canvas = b.wait_for(
            "(() => { const c = " + frame + ".document.querySelector('canvas');"
            " return c && c.width > 0 && (c.getContext('webgl2') || c.getContext('webgl'))"
            " ? [c.width, c.height] : null; })()"
        )
        assert canvas[0] > 300 and canvas[1] > 200
        b.evaluate("document.getElementById('replay-frame').scrollIntoView()")
        b.pump(1.5)  # a few animation frames
        rect = b.evaluate(
            "(() => { const r = document.getElementById('replay-frame').getBoundingClientRect();"
            " return {x: r.x + window.scrollX, y: r.y + window.scrollY, width: r.width,"
            " height: r.height}; })()"
        )
        img = _shot(b, rect).astype(int)
        assert img.std() > 10, "replay area is blank"
        board = (np.abs(img - BOARD_RGB).max(axis=2) < 25).mean()
        assert board > 0.01, f"board not drawn (fraction {board:.4f})"
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 100  # a shaded 3D scene, not flat
        assert b.errors() == []
        remote = [u for u in b.requests() if not u.startswith(("file:", "data:", "about:"))]
        assert remote == [], f"the report reached for the network: {remote[:3]}"
    finally:
        b.close()
