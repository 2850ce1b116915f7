"""The studio end to end in a real headless chromium, as a user: the studio and a sim-server are
started with ``magnasketch`` like a user starts them, the page is driven through its own buttons,
drop zone and space bar. Screenshots of each step go to docs/studio/."""

from __future__ import annotations

import csv
import http.server
import json
import shlex
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from results.cdp import Browser

from magnasketch.flightlog import MODES

from .browser import (
    click,
    drop_file,
    events,
    open_page,
    pick_file,
    post,
    press_space,
    shot,
    text,
)
from .conftest import Running

CIRCLE_SVG = ('<svg xmlns="http://www.w3.org/2000/svg" width="250" height="250" '
              'viewBox="0 0 250 250"><circle cx="125" cy="125" r="100" fill="none" '
              'stroke="black"/></svg>')  # fmt: skip
"""100 px at 96 dpi: a 26.5 mm radius circle at native size (fit shrink)."""
COMPARED = ("strokes.svg", "preview.png", "reference.csv", "trajectory.csv", "setpoints.csv",
            "log.csv", "ink.png", "metrics.json")  # fmt: skip
"""The CLI and the studio write these byte for byte alike; report.html and replay.html embed the
3D scene's random object ids (uuid1), so they differ in those only."""


@pytest.fixture(scope="module")
def page(chromium_exe: str, studio: Running) -> Iterator[Browser]:
    b = Browser(chromium_exe, width=1280, height=1000)
    try:
        for domain in ("Runtime", "Log", "Page", "Network", "DOM"):
            b.call(f"{domain}.enable")
        open_page(b, f"{studio.base}/?token={studio.token}")
        yield b
    finally:
        b.close()


@pytest.fixture(scope="module")
def drawn(page: Browser, studio: Running, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Drop the circle SVG with fit 'shrink', see the preview, rehearse it; the drawing's id, its
    folder, and the CLI run of the command the preview shows (started at the same time)."""
    shot(page, "01-page")
    page.evaluate("document.getElementById('opt-fit').value = 'shrink'")
    drop_file(page, "circle.svg", CIRCLE_SVG)
    page.wait_for("!document.getElementById('preview').hidden", timeout_s=60)
    page.wait_for("document.getElementById('preview-img').naturalWidth > 0")
    shot(page, "02-preview", "step-preview")
    # the command the page shows, run as it is (only -o changed), alongside the rehearsal
    args = shlex.split(text(page, "command"))
    assert args[0] == "magnasketch" and args[-2] == "-o"
    cli_out = tmp_path_factory.mktemp("cli") / "out"
    cli = subprocess.Popen([sys.executable, "-m", "magnasketch", *args[1:-1], str(cli_out)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    t0 = time.monotonic()
    click(page, "rehearse")  # a clean checkout compiles the numba kernels first: minutes, once
    page.wait_for("!document.getElementById('rehearse-result').hidden", timeout_s=600)
    page.wait_for("S.inkImg && S.inkImg.complete && S.inkImg.naturalWidth > 0")
    shot(page, "03-rehearsed", "step-rehearse")
    folder = Path(args[-1])
    return {"id": page.evaluate("S.drawing"), "rehearse_s": time.monotonic() - t0, "cli": cli,
            "cli_out": cli_out, "folder": folder}  # fmt: skip


def test_preview_shows_the_strokes_order_time_and_batteries(page: Browser, drawn: dict) -> None:
    nums = text(page, "preview-numbers")
    assert "1 (0 pen lifts)" in nums  # one stroke, no lift
    length_mm = page.evaluate("S.preview.summary.pen_down_m") * 1e3
    assert 2 * 3.14159 * 26.46 * 0.97 < length_mm < 2 * 3.14159 * 26.46 * 1.03
    assert "estimated flight time" in nums and "batteries" in nums
    assert page.evaluate("S.preview.batteries") == 1
    flight_s = page.evaluate("S.preview.flight_s")
    assert flight_s > page.evaluate("S.preview.plan.duration_s") > 1
    assert "magnasketch draw" in text(page, "command")
    assert js_errors(page) == []


def test_rehearsal_shows_ink_over_strokes_and_the_reports_verdict(
    page: Browser, drawn: dict, studio: Running
) -> None:
    verdict = text(page, "verdict")
    assert verdict.startswith("Drew ") and "mm from them on average" in verdict
    assert "Ink against the strokes" in text(page, "tables")
    # the ink canvas: dark ink pixels where the strokes are (not only the blue strokes)
    dark = page.evaluate(
        "(() => { const c = document.getElementById('ink-canvas'), d = c.getContext('2d')"
        ".getImageData(0, 0, c.width, c.height).data; let n = 0;"
        " for (let i = 0; i < d.length; i += 4) if (d[i] < 90 && d[i+1] < 90 && d[i+2] < 120) n++;"
        " return n; })()"
    )
    assert dark > 50
    folder = studio.work / "drawings" / drawn["id"]
    assert page.evaluate("document.getElementById('replay-link').href").endswith(
        "/replay.html?token=" + studio.token
    )
    assert (folder / "replay.html").is_file() and (folder / "report.html").is_file()
    assert [e for e in page.requests() if "/replay.html" in e] == []  # a link, not loaded


def test_the_cli_makes_the_same_files(drawn: dict) -> None:
    """``magnasketch draw`` with the arguments the page shows writes the studio's files."""
    out, err = drawn["cli"].communicate(timeout=600)
    assert drawn["cli"].returncode == 0, err
    assert "report:" in out
    for name in COMPARED:
        assert (drawn["cli_out"] / name).read_bytes() == (drawn["folder"] / name).read_bytes(), name


def test_scoring_the_ink_and_a_photo_gives_the_scores_numbers(
    page: Browser, drawn: dict, tmp_path: Path
) -> None:
    """The rehearsal's ink, then the same image picked as a "photo": the same numbers as
    ``magnasketch score``."""
    from magnasketch.score.run import score

    click(page, "score-ink")
    page.wait_for("document.getElementById('score-verdict').textContent.startsWith('Drew')", 60)
    want = score(drawn["folder"], None).metrics["coverage"]
    assert f"{want * 100:.1f} %" in text(page, "score-tables")
    photo = tmp_path / "board.png"
    photo.write_bytes((drawn["folder"] / "ink.png").read_bytes())
    page.evaluate("document.getElementById('score-verdict').textContent = ''")
    pick_file(page, "#photo", photo)
    page.wait_for("document.getElementById('score-verdict').textContent.startsWith('Drew')", 60)
    assert "uploads" in text(page, "score-source")  # the uploaded copy was scored
    assert f"{want * 100:.1f} %" in text(page, "score-tables")
    shot(page, "09-score", "step-score")


def test_fly_on_sim_server_and_land_mid_drawing_after_a_reload(
    page: Browser, drawn: dict, studio: Running, sim_server: Running
) -> None:
    page.evaluate(f"document.getElementById('uri').value = '{sim_server.base}'")
    click(page, "checks")
    page.wait_for("S.checksOk === true", timeout_s=90)
    checks = text(page, "checks-list")
    assert "battery" in checks and "estimator converged" in checks and "supervisor" in checks
    assert "dry run: all checks passed, nothing was armed" in checks
    shot(page, "04-checks", "step-fly")
    click(page, "fly")
    page.wait_for("S.tel && ['takeoff', 'goto', 'descend', 'hold'].includes(S.tel.mode)", 30)
    page.call("Page.reload")  # the page goes away mid-flight; the flight does not
    page.wait_for("document.readyState === 'complete' && S.flying === true", 30)
    page.wait_for("S.tel && S.tel.mode === 'draw' && S.ink.filter(Boolean).length > 3", 30)
    # the server busy with a preview of the cat (in its worker) when LAND comes
    page.evaluate("api('/api/preview', {source: {kind: 'example', value: 'cat'}}); true")
    press_space(page)  # LAND as soon as the ink shows: the screenshot after it shows the ink
    page.wait_for("S.landMs !== undefined", 10)
    assert page.evaluate("S.landMs") < 1000
    shot(page, "05-landing", "step-fly")
    page.wait_for("S.flight && S.flight.status && S.flying === false", 60)
    assert page.evaluate("S.flight.status") == "aborted"
    assert page.evaluate("S.flight.land_sent") is True
    shot(page, "06-landed", "step-fly")
    hrefs = page.evaluate("[...document.querySelectorAll('#flight-files a')].map(a => a.href)")
    assert len(hrefs) == 4
    with urllib.request.urlopen(hrefs[1], timeout=10) as r:  # the flight's own flight.json
        assert hrefs[1].endswith(f"/flight.json?token={studio.token}")
        assert json.load(r)["status"] == "aborted"
    n = page.evaluate("S.flight.flight")
    log_csv = studio.work / "drawings" / drawn["id"] / "flights" / f"{n:03d}" / "log.csv"
    modes = [MODES[int(float(r["mode"]))] for r in csv.DictReader(log_csv.open())]
    rows = [r for r in csv.DictReader(log_csv.open())]
    draw_rows = modes.count("draw")
    planned = sum(1 for _ in (studio.work / "drawings" / drawn["id"] / "setpoints.csv").open()) - 1
    assert 0 < draw_rows < 0.9 * planned  # stopped mid-drawing
    assert modes.index("abort") > modes.index("draw") and modes[-1] == "landed"
    assert float(rows[-1]["est_z"]) < 0.01  # on the board's surface
    assert "land-sent" in studio.log_text() and '"status": "aborted"' in studio.log_text()
    deadline = time.monotonic() + 20
    while "flight_001: landed" not in sim_server.log_text() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert "flight_001: landed" in sim_server.log_text()  # the virtual drone's own account
    tel = [e for e in events(studio.base, studio.token, "flight-done") if e["kind"] == "telemetry"]
    airborne = [e["time"] for e in tel if e["mode"] not in ("idle", "landed")]
    rate = (len(airborne) - 1) / (airborne[-1] - airborne[0])
    gap = max(b - a for a, b in zip(airborne, airborne[1:], strict=False))
    print(f"telemetry: {rate:.1f} Hz over the flight, longest gap {gap * 1e3:.0f} ms")
    assert rate >= 10, rate
    # 20 Hz; the gap is a stall of the whole loaded machine (seen: 0.5 s at load 14, 1.01 s in a
    # CI run beside two benchmarks), not of the page: the rate above is the requirement
    assert gap < 2.5, gap


def test_a_bad_upload_shows_one_clear_message(page: Browser) -> None:
    page.evaluate("document.getElementById('message').hidden = true")
    drop_file(page, "broken.svg", '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L')
    page.wait_for("!document.getElementById('message').hidden", 60)
    msg = text(page, "message")
    shot(page, "07-bad-upload", "message")
    assert "broken" in msg.lower() or "svg" in msg.lower(), msg
    assert "\n" not in msg and "Traceback" not in msg and len(msg) < 400


def js_errors(b: Browser) -> list[str]:
    """Script errors on the page (the 400 answers to bad input are expected, not errors)."""
    return [e for e in b.errors() if not e.startswith("log: Failed to load resource")]


class _Listener(http.server.ThreadingHTTPServer):
    hits: list[str]


@pytest.fixture
def listener() -> Iterator[_Listener]:
    """A local web server recording every request it gets."""

    class H(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802
            self.server.hits.append(self.path)  # type: ignore[attr-defined]
            self.send_response(200)
            self.end_headers()

        def log_message(self, *a: object) -> None:
            pass

    srv = _Listener(("127.0.0.1", 0), H)
    srv.hits = []
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def test_a_malicious_svg_runs_nothing_and_loads_nothing(
    page: Browser, studio: Running, listener: _Listener
) -> None:
    at = f"http://127.0.0.1:{listener.server_address[1]}"
    svg = (f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY ext SYSTEM "{at}/entity">]>'
           '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
           f'width="200" height="200" onload="fetch(\'{at}/onload\')">'
           f"<script>fetch('{at}/script'); document.title = 'pwned';</script>"
           f'<style>@import url({at}/style.css);</style>'
           f'<image href="{at}/image.png" width="50" height="50"/>'
           f'<image xlink:href="{at}/image2.png" width="50" height="50"/>'
           f'<use href="{at}/use.svg#a"/><path d="M 20 20 L 180 180" stroke="black"/>'
           "<text>&ext;</text></svg>")  # fmt: skip
    before = len(page.requests())
    page.evaluate("document.getElementById('message').hidden = true; S.preview = null")
    drop_file(page, "evil.svg", svg)
    page.wait_for("S.preview !== null || !document.getElementById('message').hidden", 60)
    page.pump(1.0)
    assert listener.hits == []
    assert [u for u in page.requests()[before:] if at in u] == []
    assert page.evaluate("document.title") == "Magnasketch studio"
    assert js_errors(page) == []


def test_a_request_without_the_token_is_refused(studio: Running) -> None:
    status, body = post(studio.base, "/api/land")
    assert status == 403 and "token" in body
    status, _ = post(studio.base, "/api/land", {"X-Studio-Token": studio.token})
    assert status == 200
