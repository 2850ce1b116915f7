"""Helpers for driving the studio page in the shared headless chromium (tests/results/cdp.py)."""

from __future__ import annotations

import base64
import json
import time
import urllib.request
from pathlib import Path
from typing import Any

from results.cdp import Browser

from .conftest import DOCS


def open_page(b: Browser, url: str) -> None:
    """Navigate and wait until the page asked the server for its state."""
    b.call("Page.navigate", {"url": url})
    b.wait_for("document.readyState === 'complete'")
    b.wait_for("document.getElementById('example').options.length > 0")


def drop_file(b: Browser, name: str, text: str) -> None:
    """Drop a file with ``text`` on the page's drop zone, as a user dragging it there does."""
    b.evaluate(
        "(() => { const f = new File([" + json.dumps(text) + "], " + json.dumps(name) + ");"
        " const dt = new DataTransfer(); dt.items.add(f);"
        " document.getElementById('drop').dispatchEvent(new DragEvent('drop',"
        " {dataTransfer: dt, bubbles: true, cancelable: true})); return true; })()"
    )


def pick_file(b: Browser, selector: str, path: Path) -> None:
    """Choose ``path`` in the file input ``selector``, as the file dialog does."""
    root = b.call("DOM.getDocument")["root"]["nodeId"]
    node = b.call("DOM.querySelector", {"nodeId": root, "selector": selector})["nodeId"]
    b.call("DOM.setFileInputFiles", {"files": [str(path)], "nodeId": node})


def click(b: Browser, element_id: str) -> None:
    b.evaluate(f"document.getElementById({json.dumps(element_id)}).click()")


def text(b: Browser, element_id: str) -> str:
    return b.evaluate(f"document.getElementById({json.dumps(element_id)}).textContent") or ""


def press_space(b: Browser) -> None:
    """The space bar, through the browser's input pipeline (focus on the page body)."""
    b.evaluate("document.activeElement && document.activeElement.blur()")
    for kind in ("keyDown", "keyUp"):
        b.call("Input.dispatchKeyEvent", {"type": kind, "key": " ", "code": "Space",
                                          "windowsVirtualKeyCode": 32, "text": " "})  # fmt: skip


def shot(b: Browser, name: str, element_id: str | None = None) -> Path:
    """Screenshot (of one element, else the viewport) into docs/studio/NAME.png."""
    params: dict[str, Any] = {"format": "png"}
    if element_id:
        r = b.evaluate(
            f"(() => {{ const r = document.getElementById({json.dumps(element_id)})"
            ".getBoundingClientRect(); return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()"
        )
        params.update(clip={"x": r[0], "y": r[1], "width": r[2], "height": r[3], "scale": 1},
                      captureBeyondViewport=True)  # fmt: skip
    data = base64.b64decode(b.call("Page.captureScreenshot", params)["data"])
    DOCS.mkdir(parents=True, exist_ok=True)
    out = DOCS / f"{name}.png"
    out.write_bytes(data)
    return out


def events(base: str, token: str, until_kind: str, timeout_s: float = 10) -> list[dict]:
    """The studio's events from the start, read from its SSE stream up to one of ``until_kind``."""
    out: list[dict] = []
    req = urllib.request.Request(f"{base}/api/events?since=0&token={token}")
    deadline = time.monotonic() + timeout_s
    with urllib.request.urlopen(req, timeout=timeout_s) as r:
        for raw in r:
            line = raw.decode().strip()
            if line.startswith("data: "):
                ev = json.loads(line[6:])
                out.append(ev)
                if ev["kind"] == until_kind:
                    break
            if time.monotonic() > deadline:
                break
    return out


def post(base: str, path: str, headers: dict[str, str] | None = None) -> tuple[int, str]:
    """POST with no body; (status, body)."""
    import urllib.error

    req = urllib.request.Request(base + path, data=b"{}", method="POST", headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()
