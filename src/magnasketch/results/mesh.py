"""The Crazyflie mesh for the 3D replay: a vertex-clustering decimation of the paper's CAD mesh.

``python -m magnasketch.results.mesh SRC.obj OUT.npz`` builds ``assets/crazyflie_v2.npz`` from
``Crazyflie_v2.obj`` (+ ``.mtl``; 15k vertices, cm, z up, centred on the airframe). The asset holds,
per material, float32 vertices (m, body frame) and int32 triangles plus an RGB colour; see
``assets/PROVENANCE.md``. :func:`load_drone_mesh` returns None when the asset is absent.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ASSET = Path(__file__).parent / "assets" / "crazyflie_v2.npz"


def read_obj(path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, tuple]]:
    """(vertices (V, 3), {material: faces (F, 3) 0-based}, {material: Kd rgb}) of a triangle OBJ."""
    p = Path(path)
    verts: list[list[float]] = []
    faces: dict[str, list[list[int]]] = {}
    cur = "default"
    for line in p.read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("usemtl"):
            cur = line.split(None, 1)[1].strip()
        elif line.startswith("f "):
            idx = [int(tok.split("/")[0]) - 1 for tok in line.split()[1:]]
            for k in range(1, len(idx) - 1):  # fan-triangulate polygons
                faces.setdefault(cur, []).append([idx[0], idx[k], idx[k + 1]])
    colors: dict[str, tuple] = {}
    mtl = p.with_suffix(".mtl")
    if mtl.is_file():
        name = None
        for line in mtl.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("newmtl"):
                name = line.split(None, 1)[1].strip()
            elif line.startswith("Kd") and name is not None:
                colors[name] = tuple(float(x) for x in line.split()[1:4])
    return np.array(verts), {k: np.array(v) for k, v in faces.items()}, colors


def decimate(verts: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices of each ``cell``-sized voxel into their mean, drop
    collapsed and duplicate triangles. Returns (vertices, faces) of the used vertices only."""
    used = np.unique(faces)
    key = np.floor(verts[used] / cell).astype(np.int64)
    _, cluster = np.unique(key, axis=0, return_inverse=True)
    cluster = cluster.ravel()
    n = cluster.max() + 1
    new_v = np.zeros((n, 3))
    np.add.at(new_v, cluster, verts[used])
    new_v /= np.bincount(cluster, minlength=n)[:, None]
    remap = np.full(len(verts), -1)
    remap[used] = cluster
    f = remap[faces]
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[ok]
    f = f[np.unique(np.sort(f, axis=1), axis=0, return_index=True)[1]]
    return new_v, f


def build_asset(src: str | Path, out: str | Path, cell_cm: float = 0.12) -> dict[str, int]:
    """Decimate ``src`` (cm) into ``out`` (m); returns vertex/face counts before and after."""
    verts, faces, colors = read_obj(src)
    arrays: dict[str, np.ndarray] = {}
    nv = nf = 0
    for i, (name, fc) in enumerate(sorted(faces.items())):
        v, f = decimate(verts, fc, cell_cm)
        arrays[f"v{i}"] = (v / 100.0).astype(np.float32)
        arrays[f"f{i}"] = f.astype(np.int32)
        arrays[f"c{i}"] = np.array(colors.get(name, (0.5, 0.5, 0.5)), np.float32)
        nv, nf = nv + len(v), nf + len(f)
    np.savez_compressed(out, **arrays)
    return {"vertices_in": len(verts), "faces_in": sum(len(f) for f in faces.values()),
            "vertices_out": nv, "faces_out": nf}  # fmt: skip


def load_drone_mesh() -> list[tuple[np.ndarray, np.ndarray, int]] | None:
    """[(vertices (V, 3) m, faces (F, 3), 0xRRGGBB colour)] per part, or None without the asset."""
    if not ASSET.is_file():
        return None
    with np.load(ASSET) as z:
        parts = []
        for i in range(sum(1 for k in z.files if k.startswith("v"))):
            r, g, b = (int(round(255 * c)) for c in z[f"c{i}"])
            parts.append((z[f"v{i}"].astype(float), z[f"f{i}"], (r << 16) | (g << 8) | b))
    return parts


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python -m magnasketch.results.mesh SRC.obj OUT.npz")
    print(build_asset(sys.argv[1], sys.argv[2]))
