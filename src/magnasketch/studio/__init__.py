"""``magnasketch studio``: a local browser app over the library the CLI uses.

The page holds no logic: it sends the user's choices, the server turns them into the same library
calls the CLI makes and streams what happens back over server-sent events.

- :mod:`~magnasketch.studio.workspace`: the work folder; uploads, drawing folders, safe names
- :mod:`~magnasketch.studio.inputs`: page choices -> input spec and configuration (the CLI's parsers)
- :mod:`~magnasketch.studio.preview`: strokes, preview PNG, plan duration, batteries, notes
- :mod:`~magnasketch.studio.jobs`: rehearsal (``run_draw``), checks and flight (the ``fly`` command)
  in their own processes, and LAND
- :mod:`~magnasketch.studio.telemetry`: live telemetry from the flight's log as it is written
- :mod:`~magnasketch.studio.server`: the Starlette app, token and host checks, routes, SSE
"""

from magnasketch.studio.server import create_app

__all__ = ["create_app"]
