"""`magnasketch studio`: the local browser app (draw, preview, rehearse, fly)."""

from __future__ import annotations

from pathlib import Path

import typer

from magnasketch.cli.app import app
from magnasketch.cli.options import ConfigOpt, PresetOpt


@app.command("studio")
def studio_cmd(
    port: int = typer.Option(8765, "--port", help="TCP port (0: any free one)."),
    host: str = typer.Option(
        "127.0.0.1",
        "--host",
        help="Address to serve on. Anything but loopback is reachable by others: the page then "
        "opens only with the token in the printed URL.",
    ),
    work: Path = typer.Option(
        Path("studio-work"), "--work", "-w", help="Work folder: uploads, drawings, flights."
    ),
    preset: str | None = PresetOpt,
    config: Path | None = ConfigOpt,
) -> None:
    """Serve the studio and print its URL: drop a drawing, see its strokes, order, time and
    batteries, rehearse it on the simulator, check and fly a drone with a LAND button."""
    import logging
    import socket
    import sys

    from magnasketch.config import load_config
    from magnasketch.errors import UserError
    from magnasketch.studio.server import Studio, create_app

    try:
        import uvicorn
    except ImportError:
        raise UserError("the studio needs starlette and uvicorn: pip install 'magnasketch[studio]'") from None
    if config is not None:
        load_config(preset, config)  # a bad --config is one line now, not on the first preview
    if not 0 <= port < 65536:
        raise UserError(f"--port {port}: give 0..65535")
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError as e:
        import errno

        fix = ("try another --port" if e.errno == errno.EADDRINUSE
               else "give an address of this machine with --host, e.g. 127.0.0.1")  # fmt: skip
        raise UserError(f"cannot serve on {host}:{port}: {e.strerror}; {fix}") from None
    studio = Studio(work.resolve(), host=host, base_config=config, preset=preset)
    logging.basicConfig(stream=sys.stderr, level=logging.WARNING, format="studio: %(message)s")
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{sock.getsockname()[1]}/?token={studio.token}"
    typer.echo(f"magnasketch studio: {url}", err=False)
    typer.echo(f"work folder: {studio.work}")
    sys.stdout.flush()
    server = uvicorn.Server(uvicorn.Config(create_app(studio), log_level="warning",
                                           timeout_graceful_shutdown=3))  # fmt: skip
    server.run(sockets=[sock])
