"""The studio's ASGI app (Starlette): the page, its token, the JSON routes and the event stream.

Safety rules kept here: every ``/api`` request carries the page's token (header
``X-Studio-Token``; the query ``?token=`` only for reads, which an EventSource or an ``<img>``
cannot send as a header); on a loopback address the ``Host`` header must be that address (a page
elsewhere cannot reach the studio through DNS rebinding), on any other address the page itself
needs the token in its URL. Files go out by id and fixed names only (:mod:`workspace`); an SVG is
never sent as ``image/svg+xml``. Heavy work never runs in the event loop.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import logging
import secrets
from concurrent.futures.process import BrokenProcessPool
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import Route

from magnasketch.errors import UserError
from magnasketch.studio import flightjob
from magnasketch.studio.calibration import Calibration
from magnasketch.studio.flightjob import Flight, check_uri
from magnasketch.studio.inputs import SHAPES, Choice, choice_from_request, examples, option_help
from magnasketch.studio.jobs import Events, Previewer, Rehearsal
from magnasketch.studio.workspace import MAX_UPLOAD_BYTES, Workspace

STATIC = Path(__file__).resolve().parent / "static"
STATIC_FILES = {"app.js": "text/javascript", "style.css": "text/css"}
LOOPBACK = ("127.0.0.1", "localhost", "::1")
LOGGED = ("rehearse-start", "rehearse-done", "rehearse-error", "checks-done", "flight-start",
          "land-sent", "flight-done", "calib-start", "calib-done")  # fmt: skip
log = logging.getLogger("magnasketch.studio")


@dataclass
class Studio:
    """The server's state: work folder, token, jobs, and the drawings previewed so far."""

    work: Path
    host: str = "127.0.0.1"
    base_config: Path | None = None
    preset: str | None = None
    token: str = field(default_factory=lambda: secrets.token_urlsafe(24))
    events: Events = field(default_factory=Events)
    choices: dict[str, Choice] = field(default_factory=dict)
    previews: dict[str, dict[str, Any]] = field(default_factory=dict)
    """The preview numbers and, once rehearsed, the run's numbers, by drawing id."""
    last: str | None = None
    """The drawing previewed last, which a reloaded page shows again."""

    def __post_init__(self) -> None:
        self.ws = Workspace(self.work)
        self.previewer: Previewer | None = None
        self.rehearsal = Rehearsal(self.events)
        self.flight = Flight(self.events, self.preset)
        self.calibration = Calibration(self.events, self.board_path, self.preset, self.base_config)

    @property
    def board_path(self) -> Path:
        """The work folder's board calibration (calibrate-board's TOML), once measured."""
        return self.work / "board.toml"

    def choice(self, drawing_id: Any) -> tuple[Choice, Path]:
        """The choice and folder of a drawing previewed in this session (UserError otherwise)."""
        folder = self.ws.drawing_dir(drawing_id)
        c = self.choices.get(drawing_id)
        if c is None:
            raise UserError("unknown drawing: preview it first")
        return c, folder


def _restored(studio: Studio) -> dict[str, Any] | None:
    """What a reloaded page shows again: the flying drawing, else the last one previewed."""
    cur = studio.flight.current
    key = cur["drawing"] if cur and studio.flight.flying else studio.last
    return studio.previews.get(key) if key else None


def _error(msg: str, status: int = 400) -> JSONResponse:
    return JSONResponse({"error": " ".join(msg.split())}, status_code=status)


async def _json(request: Request) -> dict[str, Any]:
    try:
        body = json.loads(await request.body() or b"{}")
    except ValueError:
        raise UserError("the request is not valid JSON") from None
    if not isinstance(body, dict):
        raise UserError("the request must be a JSON object")
    return body


def create_app(studio: Studio) -> Starlette:
    """The Starlette app serving ``studio``."""

    async def index(request: Request) -> Response:
        page = (STATIC / "index.html").read_text(encoding="utf-8")
        return Response(page.replace("{{TOKEN}}", studio.token), media_type="text/html",
                        headers={"Cache-Control": "no-store", **_CSP})  # fmt: skip

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in STATIC_FILES:
            return _error("not found", 404)
        return FileResponse(STATIC / name, media_type=STATIC_FILES[name])

    async def favicon(request: Request) -> Response:
        return Response(status_code=204)

    async def state(request: Request) -> Response:
        return JSONResponse({
            "examples": examples(), "shapes": list(SHAPES), "options": option_help(),
            "max_upload_bytes": MAX_UPLOAD_BYTES, "flight": studio.flight.current,
            "flying": studio.flight.flying, "rehearsing": studio.rehearsal.running,
            "drawing": _restored(studio), "calibrating": studio.calibration.running,
            "board_toml": studio.board_path.read_text() if studio.board_path.is_file() else None,
        })  # fmt: skip

    async def upload(request: Request) -> Response:
        size = int(request.headers.get("content-length") or 0)
        name = request.headers.get("x-filename", "")
        if size > MAX_UPLOAD_BYTES:
            raise UserError(f"the file is {size / 1e6:.1f} MB, more than the "
                            f"{MAX_UPLOAD_BYTES / 1e6:.0f} MB the studio accepts")  # fmt: skip
        data = bytearray()
        async for chunk in request.stream():
            data += chunk
            if len(data) > MAX_UPLOAD_BYTES:
                raise UserError(f"the file is more than the {MAX_UPLOAD_BYTES / 1e6:.0f} MB "
                                "the studio accepts")  # fmt: skip
        return JSONResponse({"upload": studio.ws.save_upload(name, bytes(data))})

    async def preview(request: Request) -> Response:
        board = studio.board_path if studio.board_path.is_file() else None
        choice = choice_from_request(await _json(request), studio.ws, studio.base_config,
                                     studio.preset, board)  # fmt: skip
        folder = studio.ws.drawing_dir(choice.id, create=True)
        from magnasketch.fileio import atomic_write_text

        atomic_write_text(folder / "settings.toml", choice.settings)
        if studio.previewer is None:
            studio.previewer = Previewer()
        try:
            result = await asyncio.wrap_future(studio.previewer.submit(choice, folder))
        except BrokenProcessPool:
            studio.previewer = None
            raise UserError("the preview worker stopped (out of memory?): try again") from None
        studio.choices[choice.id] = choice
        studio.previews[choice.id] = {"preview": {"drawing": choice.id, **result}}
        studio.last = choice.id
        return JSONResponse({"drawing": choice.id, **result})

    async def rehearse(request: Request) -> Response:
        body = await _json(request)
        choice, folder = studio.choice(body.get("drawing"))
        studio.rehearsal.start(body["drawing"], choice, folder)
        return JSONResponse({"started": True})

    async def rehearse_stop(request: Request) -> Response:
        studio.rehearsal.stop()
        return JSONResponse({"stopped": True})

    async def checks(request: Request) -> Response:
        body = await _json(request)
        _, folder = studio.choice(body.get("drawing"))
        uri = check_uri(body.get("uri"))
        res = await asyncio.to_thread(studio.flight.checks, body["drawing"], folder, uri)
        return JSONResponse(res)

    async def fly(request: Request) -> Response:
        body = await _json(request)
        _, folder = studio.choice(body.get("drawing"))
        uri = check_uri(body.get("uri"))
        if studio.rehearsal.running:
            raise UserError("a rehearsal is running: wait for it before flying")
        if studio.calibration.running:
            raise UserError("a board calibration is running: finish or cancel it before flying")
        refine = body.get("refine") or 0
        if not isinstance(refine, int) or not 0 <= refine <= 20:
            raise UserError("refine: give 1 to 20 flights")
        return JSONResponse(studio.flight.start(
            body["drawing"], folder, lambda: studio.ws.new_flight_dir(body["drawing"]), uri, refine
        ))  # fmt: skip

    async def calibrate(request: Request) -> Response:
        body = await _json(request)
        uri = check_uri(body.get("uri"))
        if studio.flight.flying:
            raise UserError("a flight is in progress: LAND it first")
        try:
            grid = int(body.get("grid", 5))
        except (TypeError, ValueError):
            raise UserError("grid: give a number of points per side") from None
        return JSONResponse({"points": await asyncio.to_thread(studio.calibration.start, uri, grid)})

    async def calibrate_next(request: Request) -> Response:
        studio.calibration.measured()
        return JSONResponse({"ok": True})

    async def calibrate_cancel(request: Request) -> Response:
        studio.calibration.cancel()
        return JSONResponse({"ok": True})

    async def score(request: Request) -> Response:
        from magnasketch.studio.scoring import score_numbers

        body = await _json(request)
        _, folder = studio.choice(body.get("drawing"))
        strokes = folder / "strokes.svg"
        if not strokes.is_file():
            raise UserError("rehearse the drawing first: the score needs its strokes")
        target = studio.ws.upload_path(body["upload"]) if body.get("upload") else folder
        if target.suffix not in ("", ".png", ".jpg"):
            raise UserError("score a photo: drop a PNG or JPEG of the board")
        if studio.previewer is None:
            studio.previewer = Previewer()
        try:
            res = await asyncio.wrap_future(studio.previewer.run(score_numbers, target, strokes))
        except BrokenProcessPool:
            studio.previewer = None
            raise UserError("the scoring worker stopped (out of memory?): try again") from None
        return JSONResponse(res, headers={"Cache-Control": "no-store"})

    async def land(request: Request) -> Response:
        return JSONResponse({"message": studio.flight.land()})

    async def scan(request: Request) -> Response:
        return JSONResponse({"uris": await asyncio.to_thread(flightjob.scan)})

    async def drawing_file(request: Request) -> Response:
        p = studio.ws.drawing_file(request.path_params["id"], request.path_params["name"])
        return _file(p)

    async def flight_file(request: Request) -> Response:
        p = studio.ws.flight_file(request.path_params["id"], int(request.path_params["n"]),
                                  request.path_params["name"])  # fmt: skip
        return _file(p)

    async def events(request: Request) -> Response:
        try:
            last = int(request.headers.get("last-event-id") or request.query_params.get("since", 0))
        except ValueError:
            last = 0

        async def stream():  # noqa: ANN202
            nonlocal last
            yield "retry: 1000\n\n"
            quiet = 0.0
            while not await request.is_disconnected():
                new = studio.events.since(last)
                for ev in new:
                    last = ev["id"]
                    yield f"id: {ev['id']}\ndata: {json.dumps(ev, default=str)}\n\n"
                quiet = 0.0 if new else quiet + 0.05
                if quiet > 10:
                    quiet = 0.0
                    yield ": keep-alive\n\n"
                await asyncio.sleep(0.05)

        return StreamingResponse(stream(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-store"})  # fmt: skip

    def on_event(ev: dict[str, Any]) -> None:
        if ev["kind"] == "rehearse-done" and ev.get("drawing") in studio.previews:
            studio.previews[ev["drawing"]]["result"] = ev["result"]
        if ev["kind"] in LOGGED:
            rest = {k: v for k, v in ev.items()
                    if k not in ("id", "kind", "time", "result", "lines", "points", "board_toml")}
            log.warning("%s %s", ev["kind"], json.dumps(rest, default=str))

    studio.events.listener = on_event

    @asynccontextmanager
    async def lifespan(app: Starlette):  # noqa: ANN202
        yield
        await asyncio.to_thread(studio.flight.close)
        studio.rehearsal.stop()
        studio.calibration.cancel()
        if studio.previewer is not None:
            studio.previewer.close()

    routes = [
        Route("/", index), Route("/static/{name}", static), Route("/favicon.ico", favicon), Route("/api/state", state),
        Route("/api/upload", upload, methods=["POST"]),
        Route("/api/preview", preview, methods=["POST"]),
        Route("/api/rehearse", rehearse, methods=["POST"]),
        Route("/api/rehearse/stop", rehearse_stop, methods=["POST"]),
        Route("/api/checks", checks, methods=["POST"]), Route("/api/fly", fly, methods=["POST"]),
        Route("/api/land", land, methods=["POST"]), Route("/api/scan", scan),
        Route("/api/calibrate", calibrate, methods=["POST"]),
        Route("/api/score", score, methods=["POST"]),
        Route("/api/calibrate/next", calibrate_next, methods=["POST"]),
        Route("/api/calibrate/cancel", calibrate_cancel, methods=["POST"]),
        Route("/api/events", events),
        Route("/api/drawing/{id}/{name}", drawing_file),
        Route("/api/flight/{id}/{n:int}/{name}", flight_file),
    ]  # fmt: skip
    async def user_error(request: Request, exc: Exception) -> Response:
        return _error(str(exc))

    async def os_error(request: Request, exc: Exception) -> Response:
        from magnasketch.cli.outputs import os_error_line

        return _error(os_error_line(exc), 500)  # type: ignore[arg-type]

    app = Starlette(routes=routes, lifespan=lifespan,
                    exception_handlers={UserError: user_error, OSError: os_error})  # fmt: skip
    return _Guard(app, studio)  # type: ignore[return-value]


_CSP = {"Content-Security-Policy": "default-src 'self'; img-src 'self' data: blob:; "
        "object-src 'none'; frame-src 'self'; base-uri 'none'; form-action 'none'",
        "X-Content-Type-Options": "nosniff", "Referrer-Policy": "no-referrer"}  # fmt: skip


def _file(p: Path) -> Response:
    kinds = {".png": "image/png", ".csv": "text/csv", ".json": "application/json",
             ".txt": "text/plain", ".toml": "text/plain", ".html": "text/html"}  # fmt: skip
    headers = {"X-Content-Type-Options": "nosniff", "Cache-Control": "no-store"}
    if p.suffix == ".svg":  # strokes.svg: a download, never rendered as live SVG
        return FileResponse(p, media_type="application/octet-stream", filename=p.name,
                            headers=headers)  # fmt: skip
    return FileResponse(p, media_type=kinds.get(p.suffix, "application/octet-stream"),
                        headers=headers)  # fmt: skip


class _Guard:
    """ASGI wrapper: the host and token checks before the app."""

    def __init__(self, app: Starlette, studio: Studio) -> None:
        self.app, self.studio = app, studio

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        req = Request(scope)
        why = self._refuse(req)
        if why is not None:
            await _error(why, 403)(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _refuse(self, req: Request) -> str | None:
        s = self.studio
        host = (req.headers.get("host") or "").rsplit(":", 1)[0].strip("[]")
        if s.host in LOOPBACK and host not in LOOPBACK:
            return f"this studio only answers on {s.host}"
        given_q = req.query_params.get("token", "")
        given_h = req.headers.get("x-studio-token", "")
        path = req.url.path
        if path == "/" and s.host not in LOOPBACK and not _same(given_q, s.token):
            return "open the studio with the URL it printed (it carries the token)"
        if path.startswith("/api/"):
            ok = _same(given_h, s.token) or (req.method == "GET" and _same(given_q, s.token))
            if not ok:
                return "refused: this request lacks the studio's token (reload the page)"
        return None


def _same(a: str, b: str) -> bool:
    return bool(a) and hmac.compare_digest(a.encode(), b.encode())
