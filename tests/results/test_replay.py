"""3D replay: the recorded meshcat scene animates the drone along the log and reveals the ink."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from magnasketch.results.meshcat_offline import viewer_js
from magnasketch.results.replay import replay_from_log, replay_html
from magnasketch.results.settings import ResultsConfig

from . import synth


def commands(page: str) -> list[dict]:
    blobs = re.search(r"var blobs = \[(.*?)\];", page, re.S).group(1)
    return [
        umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', blobs)
    ]


def test_replay_page_is_offline_and_animates(tmp_path: Path) -> None:
    cfg = ResultsConfig(replay_fps=10.0, replay_ink_chunks=5)
    t = np.arange(0, 4.0, 0.01)
    pos = np.column_stack([0.1 * t, np.zeros_like(t), np.where(t < 1, 0.05, 0.0)])
    page = replay_html(t, pos, ink=t >= 1, strokes=[pos[:, :2]], cfg=cfg, title="unit")
    assert viewer_js() in page  # the bundled viewer is inline
    rest = page.replace(viewer_js(), "")
    assert "MeshCat.Viewer" in rest and "<script src" not in rest and "http" not in rest
    cmds = commands(page)
    kinds = [c["type"] for c in cmds]
    assert kinds[-1] == "set_animation" and kinds.count("set_animation") == 1
    paths = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {"/meshcat/board", "/meshcat/strokes", "/meshcat/drone/stylus"} <= paths
    clips = {a["path"]: a["clip"] for a in cmds[-1]["animations"]}
    drone = clips["/meshcat/drone"]
    assert drone["fps"] * 3.99 == pytest.approx(40)  # 3.99 s at ~10 fps: 41 frames in real time
    track = next(tr for tr in drone["tracks"] if tr["name"] == ".position")
    assert len(track["keys"]) == 41
    np.testing.assert_allclose(track["keys"][20]["value"], pos[200] + [0, 0, cfg.stylus_length_m])
    inks = {p: c for p, c in clips.items() if p.startswith("/meshcat/ink/")}
    assert 3 <= len(inks) <= 5  # inking starts at 1 s: chunks 0 (0-0.8 s) is empty
    appear = sorted(
        c["tracks"][0]["keys"][-1]["time"] / c["fps"] for c in inks.values()
    )  # seconds at which each chunk becomes visible
    assert appear[0] >= 1.0 - 1e-9 and np.all(np.diff(appear) > 0)
    for c in inks.values():
        keys = c["tracks"][0]["keys"]
        assert keys[0]["value"] is False and keys[-1]["value"] is True


def test_replay_from_log_uses_true_pose_and_ink_columns(tmp_path: Path) -> None:
    log = synth.synthetic_log(tmp_path)
    cfg = ResultsConfig(replay_fps=5.0)
    cmds = commands(replay_from_log(log, cfg=cfg))
    clip = next(a["clip"] for a in cmds[-1]["animations"] if a["path"] == "/meshcat/drone")
    pos = next(tr for tr in clip["tracks"] if tr["name"] == ".position")["keys"]
    true = log.cols("true_x", "true_y", "true_z")
    np.testing.assert_allclose(pos[0]["value"], true[0] + [0, 0, cfg.stylus_length_m], atol=1e-9)
    ink_objs = [c for c in cmds if c["type"] == "set_object" and "/ink/" in c["path"]]
    assert ink_objs  # the log's ink column drives the ink
    cfg_est = ResultsConfig(replay_fps=5.0, replay_source="est")
    clip = next(
        a["clip"]
        for a in commands(replay_from_log(log, cfg=cfg_est))[-1]["animations"]
        if a["path"] == "/meshcat/drone"
    )
    pos = next(tr for tr in clip["tracks"] if tr["name"] == ".position")["keys"]
    est = log.cols("est_x", "est_y", "est_z")
    np.testing.assert_allclose(pos[0]["value"], est[0] + [0, 0, cfg.stylus_length_m], atol=1e-9)


def test_drone_is_the_decimated_paper_mesh_unless_simple(tmp_path: Path) -> None:
    from magnasketch.results.mesh import load_drone_mesh

    parts = load_drone_mesh()
    assert parts is not None and len(parts) == 8
    v = np.vstack([p[0] for p in parts])
    assert 1000 < len(v) < 5000  # decimated from 15k
    assert 0.045 < v[:, 0].max() < 0.056 and v[:, 2].max() < 0.02  # metres, centred, z up
    t = np.arange(0, 1.0, 0.01)
    pos = np.zeros((len(t), 3))
    mesh_paths = {c["path"] for c in commands(replay_html(t, pos)) if c["type"] == "set_object"}
    assert "/meshcat/drone/mesh0" in mesh_paths and "/meshcat/drone/arm0" not in mesh_paths
    simple = replay_html(t, pos, cfg=ResultsConfig(replay_drone="simple"))
    paths = {c["path"] for c in commands(simple) if c["type"] == "set_object"}
    assert "/meshcat/drone/arm0" in paths and "/meshcat/drone/mesh0" not in paths


def test_mesh_decimation_merges_a_voxel_and_drops_collapsed_faces() -> None:
    from magnasketch.results.mesh import decimate

    v = np.array([[0, 0, 0], [0.01, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 2, 3], [2, 4, 3]])
    nv, nf = decimate(v, f, cell=0.1)
    assert len(nv) == 4  # vertices 0 and 1 merged
    assert len(nf) == 2  # [0,1,2] collapsed, [0,2,3] and [1,2,3] became the same triangle
