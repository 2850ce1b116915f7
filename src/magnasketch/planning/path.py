"""Paths made of straight lines and circular arcs in 3D, and corner rounding of polylines.

A polyline's corners are replaced by arcs tangent to both neighbouring segments (junction
deviation, as grbl and saxi do for pen plotters): the arc passes at most ``deviation_m`` from the
vertex and never uses more than half of a neighbouring segment. The resulting path has a
continuous tangent, so a finite speed through a corner needs only finite acceleration
(centripetal ``v^2 / R``). Corners sharper than the cusp angle are not rounded: the path is split
there and the motion stops at the vertex.

All positions are in metres in the board frame; arc length ``s`` in metres from the path start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LINE, ARC = 0, 1
_MIN_LEN_M = 1e-9


@dataclass(frozen=True)
class Path:
    """A G1-continuous chain of primitives, stored as arrays (one row per primitive).

    kind: LINE or ARC. s0/length: start arc length and length (m). For a line ``p0`` is its start
    and ``e1`` its unit direction. For an arc ``p0`` is the centre, ``e1`` the unit vector from the
    centre to the arc start, ``e2`` the unit tangent at the start, ``radius`` its radius (m): the
    point at local arc length ``u`` is ``p0 + R (cos(u/R) e1 + sin(u/R) e2)``.
    """

    kind: np.ndarray
    s0: np.ndarray
    length: np.ndarray
    p0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    radius: np.ndarray

    @property
    def total_length(self) -> float:
        """Path length (m)."""
        return float(self.s0[-1] + self.length[-1]) if len(self.s0) else 0.0

    @property
    def curvature(self) -> np.ndarray:
        """Curvature of each primitive (1/m): 0 on lines, 1/R on arcs."""
        k = np.zeros(len(self.kind))
        arc = self.kind == ARC
        k[arc] = 1.0 / self.radius[arc]
        return k

    def end_tangents(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents at the start and at the end of each primitive, (P, 3) each."""
        start = np.where((self.kind == ARC)[:, None], self.e2, self.e1)
        end = start.copy()
        arc = self.kind == ARC
        if arc.any():
            phi = (self.length[arc] / self.radius[arc])[:, None]
            end[arc] = -np.sin(phi) * self.e1[arc] + np.cos(phi) * self.e2[arc]
        return start, end

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), unit tangent and curvature vector kappa*N (1/m) at arc lengths ``s``.

        Each output has shape (len(s), 3); ``s`` is clipped to the path.
        """
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.total_length)
        i = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.s0) - 1)
        u = np.minimum(s - self.s0[i], self.length[i])[:, None]
        p0, e1, e2 = self.p0[i], self.e1[i], self.e2[i]
        pos = p0 + u * e1
        tan = e1.copy()
        kn = np.zeros_like(pos)
        arc = self.kind[i] == ARC
        if arc.any():
            r = self.radius[i][arc][:, None]
            phi = u[arc] / r
            c, sn = np.cos(phi), np.sin(phi)
            radial = c * e1[arc] + sn * e2[arc]
            pos[arc] = p0[arc] + r * radial
            tan[arc] = -sn * e1[arc] + c * e2[arc]
            kn[arc] = -radial / r
        return pos, tan, kn


def line_path(a: np.ndarray, b: np.ndarray) -> Path:
    """The straight path from ``a`` to ``b`` (3-vectors, m)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = float(np.linalg.norm(d))
    u = d / n if n > 0 else np.array([1.0, 0.0, 0.0])
    return _pack([(LINE, n, a, u, np.zeros(3), 0.0)])


def clean_polyline(points: np.ndarray, min_step_m: float = _MIN_LEN_M) -> np.ndarray:
    """Drop points closer than ``min_step_m`` to the previous kept one; the first and last points
    are kept exactly (the last replaces the last kept point if the two are too close)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return p
    keep = [0]
    for i in range(1, len(p)):
        if np.linalg.norm(p[i] - p[keep[-1]]) > min_step_m:
            keep.append(i)
    if keep[-1] != len(p) - 1:
        if len(keep) > 1:
            keep[-1] = len(p) - 1
        elif np.linalg.norm(p[-1] - p[0]) > _MIN_LEN_M:
            keep.append(len(p) - 1)
    return p[keep]


def split_at_cusps(points: np.ndarray, cusp_angle_deg: float) -> list[np.ndarray]:
    """Split a cleaned polyline where its direction turns by more than ``cusp_angle_deg``.

    Consecutive pieces share the cusp vertex. A polyline of one point is returned as is.
    """
    if len(points) < 3:
        return [points]
    d = np.diff(points, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cos_turn = np.einsum("ij,ij->i", u[:-1], u[1:])
    cusp = np.nonzero(cos_turn < np.cos(np.radians(cusp_angle_deg)))[0] + 1
    pieces, start = [], 0
    for c in cusp:
        pieces.append(points[start : c + 1])
        start = c
    pieces.append(points[start:])
    return pieces


def rounded_path(points: np.ndarray, deviation_m: float) -> Path:
    """The polyline ``points`` ((N, 3), N >= 2, no repeated points) with corners rounded by arcs.

    Each arc is tangent to both segments at a vertex and deviates at most ``deviation_m`` from
    the vertex; two arcs never overlap (each gets at least half of a shared segment, more if the
    other needs less). The first and last points are kept exactly.
    """
    p = np.asarray(points, dtype=float)
    d = np.diff(p, axis=0)
    seg_len = np.linalg.norm(d, axis=1)
    u = d / seg_len[:, None]
    n_v = len(p)
    turn = np.zeros(n_v)
    turn[1:-1] = np.arccos(np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0))
    turn[turn < 1e-9] = 0.0
    half = np.cos(turn / 2)  # sine of half the interior angle
    want = np.zeros(n_v)  # tangent length each vertex's deviation allows
    bend = (turn > 0) & (deviation_m > 0)
    with np.errstate(divide="ignore", invalid="ignore"):  # tiny turns: cos = 1, unlimited arc
        w = deviation_m * half[bend] / (1.0 - half[bend]) * np.tan(turn[bend] / 2)
    want[bend] = np.where(np.isnan(w), np.inf, w)
    # A segment is shared by the arcs at its two ends: each gets what it wants if the other
    # leaves room, and at least half of it.
    tangent_len = np.zeros(n_v)
    radius = np.zeros(n_v)
    for j in range(1, n_v - 1):
        if turn[j] == 0:
            continue
        room_in = seg_len[j - 1] - min(want[j - 1], 0.5 * seg_len[j - 1])
        room_out = seg_len[j] - min(want[j + 1], 0.5 * seg_len[j])
        t = min(want[j], room_in, room_out)
        if t > 0:
            tangent_len[j], radius[j] = t, t / np.tan(turn[j] / 2)
        else:
            turn[j] = 0.0
    prims = []
    for i in range(n_v - 1):
        a = p[i] + u[i] * tangent_len[i]
        length = seg_len[i] - tangent_len[i] - tangent_len[i + 1]
        if length > _MIN_LEN_M or (i == 0 and n_v == 2):
            prims.append((LINE, max(length, 0.0), a, u[i], np.zeros(3), 0.0))
        j = i + 1
        if j < n_v - 1 and radius[j] > 0:
            start = p[j] - u[j - 1] * tangent_len[j]
            normal = u[j] - (u[j] @ u[j - 1]) * u[j - 1]
            normal /= np.linalg.norm(normal)
            centre = start + radius[j] * normal
            prims.append((ARC, radius[j] * turn[j], centre, -normal, u[j - 1], radius[j]))
    if not prims:
        prims.append((LINE, float(seg_len.sum()), p[0], u[0], np.zeros(3), 0.0))
    return _pack(prims)


def _pack(prims: list[tuple[int, float, np.ndarray, np.ndarray, np.ndarray, float]]) -> Path:
    kind = np.array([q[0] for q in prims], dtype=int)
    length = np.array([q[1] for q in prims], dtype=float)
    s0 = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    return Path(
        kind=kind,
        s0=s0,
        length=length,
        p0=np.array([q[2] for q in prims], dtype=float),
        e1=np.array([q[3] for q in prims], dtype=float),
        e2=np.array([q[4] for q in prims], dtype=float),
        radius=np.array([q[5] for q in prims], dtype=float),
    )
