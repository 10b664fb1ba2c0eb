"""Points on a triangle mesh: where driving points sit on a 3D target surface.

A point on the surface is a triangle and barycentric coordinates, so it moves
with the mesh. Points come there two ways: from the image plane (monocular
capture) by casting a ray along −z onto the front-most triangle, or from 3D
(stereo capture) as the closest surface point.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import scipy.sparse as sp
from nodeflow_capture.errors import InputError


@dataclass(frozen=True)
class SurfacePoints:
    """Points fixed to a mesh's surface.

    Attributes
    ----------
    triangle : (c,) int64
        The triangle each point lies in.
    barycentric : (c, 3) float64
        Its weights on that triangle's three vertices (summing to 1).
    """

    triangle: np.ndarray
    barycentric: np.ndarray

    def positions(self, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """(c, 3) positions on the mesh with these vertices (N, 3)."""
        corners = np.asarray(vertices, np.float64)[triangles[self.triangle]]
        return np.einsum("cb,cbd->cd", self.barycentric, corners)

    def matrix(self, triangles: np.ndarray, n_vertices: int) -> sp.csr_matrix:
        """(c, N) sparse matrix taking vertex positions to the points' positions."""
        rows = np.repeat(np.arange(len(self.triangle)), 3)
        return sp.csr_matrix((self.barycentric.ravel(), (rows, triangles[self.triangle].ravel())),
                             shape=(len(self.triangle), n_vertices))


def barycentric(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(c, 3) barycentric coordinates of points (c, d) with respect to triangles (c, 3, d)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00, d01, d11 = (np.sum(v0 * v0, 1), np.sum(v0 * v1, 1), np.sum(v1 * v1, 1))
    d20, d21 = np.sum(v2 * v0, 1), np.sum(v2 * v1, 1)
    den = d00 * d11 - d01 * d01
    den = np.where(np.abs(den) > 1e-300, den, 1.0)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.column_stack([1 - v - w, v, w])


def closest_points(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> SurfacePoints:
    """The surface points nearest to 3D ``points`` (c, 3)."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    _, tri, nearest = igl.point_mesh_squared_distance(np.asarray(points, np.float64), v, f)
    tri = np.asarray(tri, np.int64)
    return SurfacePoints(tri, np.clip(barycentric(nearest, v[f[tri]]), 0.0, 1.0))


def project_front(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray,
                  chunk: int = 64) -> SurfacePoints:
    """Surface points hit by rays along −z through plane points (c, 2): the front-most triangle.

    A point outside the mesh's silhouette goes to the silhouette's nearest triangle
    (closest point of the mesh flattened onto the x-y plane).
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    p = np.asarray(points, np.float64)
    corners = v[f]
    xy = corners[:, :, :2]
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    tri = np.full(len(p), -1, np.int64)
    bary = np.zeros((len(p), 3))
    for start in range(0, len(p), chunk):
        q = p[start:start + chunk]
        inside_box = ((q[:, None, :] >= lo[None] - 1e-9) & (q[:, None, :] <= hi[None] + 1e-9)).all(axis=2)
        for row, candidates in enumerate(inside_box):
            ids = np.flatnonzero(candidates)
            if ids.size == 0:
                continue
            w = barycentric(np.repeat(q[row][None], ids.size, 0), xy[ids])
            hit = (w >= -1e-9).all(axis=1)
            if not hit.any():
                continue
            ids, w = ids[hit], w[hit]
            depth = np.einsum("cb,cb->c", w, corners[ids, :, 2])
            best = int(np.argmax(depth))
            tri[start + row], bary[start + row] = ids[best], np.clip(w[best], 0.0, 1.0)
    missing = tri < 0
    if missing.any():
        flat = v.copy()
        flat[:, 2] = 0.0
        fallback = closest_points(np.column_stack([p[missing], np.zeros(missing.sum())]), flat, f)
        tri[missing], bary[missing] = fallback.triangle, fallback.barycentric
    bary /= bary.sum(axis=1, keepdims=True)
    return SurfacePoints(tri, bary)


def surface_normals(points: SurfacePoints, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(c, 3) unit normals at the points, interpolated from the vertex normals."""
    normals = igl.per_vertex_normals(np.asarray(vertices, np.float64), np.asarray(triangles, np.int64))
    n = np.einsum("cb,cbd->cd", points.barycentric, normals[triangles[points.triangle]])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    if np.any(length < 1e-12):
        raise InputError("target mesh: a driving point lies where the surface has no normal (degenerate)")
    return n / length
