"""Points carried by a mesh: landmarks of the mesh's first frame, followed through its vertices.

Each point is tied to the triangle of the reference mesh that holds it (or,
outside the mesh, the nearest one) by barycentric coordinates; on any later
frame the point is the same combination of that triangle's tracked vertices —
for points outside, an affine extrapolation of the triangle's motion. Points
farther from the mesh than ``reach`` are not carried (NaN).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from nodeflow_capture.capture.raster import barycentric
from nodeflow_capture.geometry import rms_radius


@dataclass(frozen=True)
class LandmarkMap:
    """How (L,) points ride on a mesh.

    Attributes
    ----------
    triangle : ndarray, (L,) int
        The triangle each point follows (-1: not carried).
    bary : ndarray, (L, 3) float64
        Its barycentric coordinates there (negative outside the triangle).
    """

    triangle: np.ndarray
    bary: np.ndarray

    @property
    def carried(self) -> np.ndarray:
        """(L,) bool: which points the mesh carries."""
        return self.triangle >= 0


def map_points(vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray,
               reach: float = 0.3) -> LandmarkMap:
    """Tie (L, 2) points (px) to a mesh of (V, 2) vertices and (F, 3) triangles on the same frame.

    ``reach`` is the largest distance from the mesh, as a share of the mesh's
    RMS radius, at which a point is still carried; NaN points are not.
    """
    v = np.asarray(vertices, np.float64)
    p = np.asarray(points, np.float64)
    corners = v[triangles]
    bary = barycentric(np.repeat(p, len(triangles), axis=0), np.tile(corners, (len(p), 1, 1)))
    bary = bary.reshape(len(p), len(triangles), 3)
    outside = np.clip(-bary, 0, None).sum(axis=2)
    best = np.argmin(outside, axis=1)
    chosen = bary[np.arange(len(p)), best]
    centroids = corners.mean(axis=1)
    nearest = np.linalg.norm(p[:, None] - centroids[None], axis=2).argmin(axis=1)
    inside = outside[np.arange(len(p)), best] <= 1e-9
    tri = np.where(inside, best, nearest)
    chosen = np.where(inside[:, None], chosen, bary[np.arange(len(p)), nearest])
    distance = _distance_to_mesh(p, corners)
    keep = np.isfinite(p).all(axis=1) & (inside | (distance <= reach * rms_radius(v)))
    return LandmarkMap(np.where(keep, tri, -1), np.where(keep[:, None], chosen, np.nan))


def carry(landmark_map: LandmarkMap, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(L, 2) positions of the mapped points under tracked (V, 2) vertices; NaN where not carried."""
    out = np.full((len(landmark_map.triangle), 2), np.nan)
    ok = landmark_map.carried
    corners = np.asarray(vertices, np.float64)[triangles[landmark_map.triangle[ok]]]
    out[ok] = np.einsum("lk,lkd->ld", landmark_map.bary[ok], corners)
    return out


def _distance_to_mesh(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(L,) distance of each point to the nearest triangle edge (0 inside is not needed), px."""
    a = corners
    b = np.roll(corners, -1, axis=1)
    ab = (b - a)[None]
    ap = points[:, None, None, :] - a[None]
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
    nearest = a[None] + t[..., None] * ab
    return np.linalg.norm(points[:, None, None, :] - nearest, axis=-1).min(axis=(1, 2))
