"""A meshcat Visualizer with no server: commands are recorded and packed into one offline HTML.

meshcat 0.3.2's ``Visualizer()`` starts a ZMQ/websocket server subprocess and its ``static_html()``
asks that server for the scene. :class:`OfflineWindow` stands in for the server window: it keeps the
same scene tree the server keeps (``meshcat.servers.tree``) and writes the same kind of page, the
bundled three.js viewer (``viewer/dist/main.min.js``) followed by the recorded msgpack commands.
Commands are decoded synchronously in order (the server's version uses one ``fetch`` per command).
"""

from __future__ import annotations

import base64
import html as html_mod
from pathlib import Path
from typing import Any


class OfflineWindow:
    """Drop-in for ``meshcat.visualizer.ViewerWindow`` that records instead of sending."""

    def __init__(self) -> None:
        import_meshcat()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.web_url = "about:blank"
        self.server_proc = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (same semantics as the server's scene tree)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        if kind == "set_animation":
            self.animation = packed
            return
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        else:
            raise ValueError(f"meshcat command {kind!r} is not supported offline")

    def commands(self) -> list[bytes]:
        """Recorded commands in scene-tree order, the animation last."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self, title: str = "Magnasketch replay", overlay_html: str = "") -> str:
        """The whole page: viewer JS inline, commands as base64 msgpack blobs, no network."""
        blobs = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in self.commands())
        return _PAGE.format(
            title=html_mod.escape(title),
            js=viewer_js(),
            blobs=blobs,
            overlay=overlay_html,
        )

    def close(self) -> None:
        """Nothing to close."""


def viewer_js() -> str:
    """The meshcat viewer bundle shipped in the meshcat package (three.js, MIT)."""
    p = Path(import_meshcat().__file__).parent / "viewer" / "dist" / "main.min.js"
    # "</script" cannot appear inside an inline script
    return p.read_text(encoding="utf-8").replace("</script", "<\\/script")


def import_meshcat() -> Any:
    """``import meshcat`` without its pyzmq deprecation warning (we never use its server)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
    return meshcat


def offline_visualizer() -> Any:
    """A ``meshcat.Visualizer`` backed by an :class:`OfflineWindow` (no server, no sockets)."""
    return import_meshcat().Visualizer(window=OfflineWindow())


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#overlay {{ position: absolute; left: 8px; bottom: 8px; font: 13px sans-serif; color: #fff;
  background: rgba(0,0,0,0.45); padding: 4px 8px; border-radius: 4px; pointer-events: none; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="overlay">{overlay}</div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var blobs = [
{blobs}
];
for (var i = 0; i < blobs.length; i++) {{
  var s = atob(blobs[i]);
  var b = new Uint8Array(s.length);
  for (var j = 0; j < s.length; j++) b[j] = s.charCodeAt(j);
  viewer.handle_command_bytearray(b);
}}
window.magnasketchReplayReady = true;
</script>
</body>
</html>
"""
