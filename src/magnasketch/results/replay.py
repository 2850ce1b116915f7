"""3D replay of a flight as one offline HTML page (meshcat's three.js viewer, no server, no network).

Shows the board (top surface at z = 0), the intended strokes, a procedural quadrotor with its stylus
and magnet, and the ink appearing as it is drawn, animated in real time along the flown positions.
Board frame, metres. The drone's position follows the project convention: it is the point that
touches the board (z = 0) when the drone is level, so the body is drawn ``stylus_length_m`` above it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from magnasketch.fileio import atomic_write_text
from magnasketch.flightlog import MODES, FlightLog
from magnasketch.model.attitude import euler_deg_to_quat, normalized, rotation_matrices
from magnasketch.results.settings import DEFAULT_RESULTS, ResultsConfig

DRAW_MODE = MODES.index("draw")


def _tf(rot: np.ndarray | None = None, trans: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.eye(4)
    if rot is not None:
        m[:3, :3] = rot
    m[:3, 3] = trans
    return m


_RX90 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # three.js cylinders run along y


def _add_drone(vis: Any, cfg: ResultsConfig) -> None:
    from meshcat import geometry as g

    from magnasketch.results.mesh import load_drone_mesh

    parts = load_drone_mesh() if cfg.replay_drone == "mesh" else None
    if parts:
        for i, (v, f, color) in enumerate(parts):
            vis[f"mesh{i}"].set_object(
                g.TriangularMeshGeometry(v, f), g.MeshPhongMaterial(color=color)
            )
    else:
        _add_simple_drone(vis, cfg)
    _add_stylus(vis, cfg)


def _add_simple_drone(vis: Any, cfg: ResultsConfig) -> None:
    from meshcat import geometry as g

    dark = g.MeshPhongMaterial(color=0x303030)
    vis["body"].set_object(g.Box([0.03, 0.03, 0.008]), dark)
    vis["pcb"].set_object(g.Box([0.022, 0.022, 0.002]), g.MeshPhongMaterial(color=0x1F6F3F))
    vis["pcb"].set_transform(_tf(trans=(0, 0, 0.005)))
    a = cfg.drone_arm_m
    for i, ang in enumerate((45, 135, 225, 315)):
        c, s = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        arm = vis[f"arm{i}"]
        arm.set_object(g.Box([a, 0.004, 0.003]), dark)
        arm.set_transform(_tf(rz, (c * a / 2, s * a / 2, 0)))
        rotor = vis[f"rotor{i}"]
        color = 0xC03030 if ang in (45, 315) else 0x3060C0  # front rotors red
        rotor.set_object(
            g.Cylinder(0.002, radius=0.023), g.MeshPhongMaterial(color=color, opacity=0.55)
        )
        rotor.set_transform(_tf(_RX90, (c * a, s * a, 0.008)))


def _add_stylus(vis: Any, cfg: ResultsConfig) -> None:
    from meshcat import geometry as g

    length = cfg.stylus_length_m
    vis["stylus"].set_object(g.Cylinder(length, radius=0.0012), g.MeshPhongMaterial(color=0xB0B0B0))
    vis["stylus"].set_transform(_tf(_RX90, (0, 0, -length / 2)))
    vis["magnet"].set_object(g.Sphere(0.004), g.MeshPhongMaterial(color=0x909098))
    vis["magnet"].set_transform(_tf(trans=(0, 0, -length)))


def _lines(points3: np.ndarray) -> Any:
    from meshcat import geometry as g

    return g.PointsGeometry(np.ascontiguousarray(points3.T, dtype=np.float32))


def replay_html(
    t: np.ndarray,
    pos: np.ndarray,
    quat: np.ndarray | None = None,
    *,
    ink: np.ndarray | None = None,
    tip: np.ndarray | None = None,
    strokes: Sequence[np.ndarray] = (),
    board_size_m: tuple[float, float] = (0.40, 0.30),
    cfg: ResultsConfig = DEFAULT_RESULTS,
    title: str = "Magnasketch replay",
) -> str:
    """The replay page for samples ``t`` (N,) s, ``pos`` (N, 3) m and ``quat`` (N, 4) scalar first.

    ``ink`` (N,) marks samples where the stylus leaves ink, at ``tip`` (N, 3) (default: ``pos``);
    ``strokes`` are the intended (M, 2) polylines shown faintly on the board.
    """
    from magnasketch.results.meshcat_offline import (
        OfflineWindow,
        import_meshcat,
        offline_visualizer,
    )

    g = import_meshcat().geometry
    from meshcat.animation import Animation

    t = np.asarray(t, float)
    pos = np.asarray(pos, float)
    n = len(t)
    if n < 2 or pos.shape != (n, 3):
        raise ValueError("replay needs at least two samples of t (N,) and pos (N, 3)")
    quat = np.tile([1.0, 0, 0, 0], (n, 1)) if quat is None else np.asarray(quat, float)
    bad = ~np.isfinite(quat).all(axis=1)
    quat[bad] = [1.0, 0, 0, 0]
    tip = pos if tip is None else np.asarray(tip, float)
    vis = offline_visualizer()
    window: OfflineWindow = vis.window
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    w, h = board_size_m
    vis["board"].set_object(g.Box([w, h, 0.004]), g.MeshLambertMaterial(color=0xF4F4EC))
    vis["board"].set_transform(_tf(trans=(0, 0, -0.002)))
    vis["frame"].set_object(
        g.Box([w + 0.03, h + 0.03, 0.003]), g.MeshLambertMaterial(color=0x3A66B0)
    )
    vis["frame"].set_transform(_tf(trans=(0, 0, -0.003)))
    z_ink = cfg.ink_z_m
    segs = []
    for s in strokes:
        s = np.asarray(s, float)
        if len(s) >= 2:
            p = np.column_stack([s[:, :2], np.full(len(s), z_ink / 2)])
            segs.append(np.stack([p[:-1], p[1:]], axis=1).reshape(-1, 3))
    if segs:
        vis["strokes"].set_object(
            g.LineSegments(_lines(np.vstack(segs)), g.LineBasicMaterial(color=0x8FB8E8))
        )
    _add_drone(vis["drone"], cfg)

    duration = float(t[-1] - t[0])
    nf = int(min(cfg.replay_max_frames, max(2, math.ceil(duration * cfg.replay_fps) + 1)))
    fps = (nf - 1) / duration if duration > 0 else cfg.replay_fps
    ft = np.linspace(t[0], t[-1], nf)
    idx = np.clip(np.searchsorted(t, ft), 0, n - 1)
    rot = rotation_matrices(normalized(quat[idx]))
    body = pos[idx] + [0.0, 0.0, cfg.stylus_length_m]
    anim = Animation(default_framerate=fps)
    for k in range(nf):
        with anim.at_frame(vis, k) as frame:
            frame["drone"].set_transform(_tf(rot[k], body[k]))

    if ink is not None:
        ink = np.asarray(ink, bool) & np.isfinite(tip).all(axis=1)
        both = ink[:-1] & ink[1:]
        i0 = np.flatnonzero(both)
        if len(i0):
            pts = np.column_stack([tip[:, :2], np.full(n, z_ink)])
            chunk = np.minimum(
                ((t[i0] - t[0]) / max(duration, 1e-9) * cfg.replay_ink_chunks).astype(int),
                cfg.replay_ink_chunks - 1,
            )
            for c in np.unique(chunk):
                sel = i0[chunk == c]
                seg = np.stack([pts[sel], pts[sel + 1]], axis=1).reshape(-1, 3)
                node = vis["ink"][f"c{c:03d}"]
                node.set_object(g.LineSegments(_lines(seg), g.LineBasicMaterial(color=0x101010)))
                node.set_property("visible", False)
                appear = int(np.searchsorted(ft, t[sel[0]]))
                with anim.at_frame(vis, 0) as frame:
                    frame["ink"][f"c{c:03d}"].set_property("visible", "boolean", appear == 0)
                if appear > 0:
                    with anim.at_frame(vis, appear) as frame:
                        frame["ink"][f"c{c:03d}"].set_property("visible", "boolean", True)

    cam = max(w, h)
    vis["/Cameras/default"].set_transform(_tf(trans=(0, 0, 0.04)))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.3 * cam, 0.75 * cam, 1.0 * cam]
    )
    vis.set_animation(anim, play=True, repetitions=1)
    overlay = (
        f"{title} &middot; {duration:.1f} s &middot; drag to orbit, Open Controls for play/time"
    )
    return window.get_scene(title=title, overlay_html=overlay)


def replay_from_log(
    log: FlightLog,
    *,
    strokes: Sequence[np.ndarray] = (),
    board_size_m: tuple[float, float] = (0.40, 0.30),
    cfg: ResultsConfig = DEFAULT_RESULTS,
    title: str = "Magnasketch replay",
) -> str:
    """Replay of one of our logs: true pose where the simulator logged it, else the estimate.

    Ink comes from the ``ink`` and ``tip_*`` columns when present, else from the draw rows.
    """
    src = cfg.replay_source
    true = log.cols("true_x", "true_y", "true_z")
    if src == "true" and np.isfinite(true).all(axis=1).mean() > 0.9:
        pos = true
        quat = log.cols("true_qw", "true_qx", "true_qy", "true_qz")
    else:
        pos = (
            log.cols("sp_x", "sp_y", "sp_z") if src == "sp" else log.cols("est_x", "est_y", "est_z")
        )
        quat = euler_deg_to_quat(log.col("roll_deg"), log.col("pitch_deg"), log.col("yaw_deg"))
    keep = np.isfinite(pos).all(axis=1) & np.isfinite(log.col("t"))
    if keep.sum() < 2:
        raise ValueError("the log has fewer than two rows with positions to replay")
    inkcol, tip = log.col("ink"), log.cols("tip_x", "tip_y", "tip_z")
    if np.isfinite(inkcol).any():
        ink, tip_use = inkcol > 0.5, np.where(np.isfinite(tip), tip, pos)
    else:
        ink, tip_use = log.col("mode") == DRAW_MODE, pos
    return replay_html(
        log.col("t")[keep],
        pos[keep],
        quat[keep],
        ink=ink[keep],
        tip=tip_use[keep],
        strokes=strokes,
        board_size_m=board_size_m,
        cfg=cfg,
        title=title,
    )


def write_replay(path: str | Path, html: str) -> Path:
    """Write a replay page atomically; returns the path."""
    atomic_write_text(path, html)
    return Path(path)
