"""The uniform face mesh (SPEC §1): Shewchuk's Triangle over the region the feature points bound.

:func:`build_mesh` triangulates the markup's outline with the feature
points as the first vertices; :func:`repose` moves an existing mesh to new
feature points by the harmonic deformation, keeping its topology.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import triangle
from nodeflow_capture.capture.harmonic import HarmonicSolver
from nodeflow_capture.errors import InputError
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.markup import Markup
from nodeflow_capture.types import Mesh


class MeshingError(InputError):
    """The feature points cannot be meshed (wrong count, degenerate outline, unknown hole)."""


def polygon_area(poly: np.ndarray) -> float:
    """Absolute area of a (K, 2) polygon, px²."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def build_mesh(points: np.ndarray, markup: Markup, target_vertices: int = 300,
               min_angle: float = 30.0, holes: tuple[str, ...] = (), min_triangle_area: float = 0.0) -> Mesh:
    """Triangulate the face region bounded by the markup outline.

    Parameters
    ----------
    points : ndarray, (H, 2)
        Feature points in markup order, px.
    markup : Markup
        Gives the outline and hole polygons.
    target_vertices : int
        Approximate vertex count (the maximum triangle area is adjusted to it).
    min_triangle_area : float
        Fewer vertices on a small face, aiming at triangles of this many px²
        (a triangle of a few pixels carries no photometric information), but
        never fewer than the feature points and ten more; 0: always
        ``target_vertices``.
    min_angle : float
        Minimum triangle angle, degrees (Triangle's quality bound).
    holes : tuple of str
        Names of markup holes (e.g. ``mouth``) left out of the mesh.

    Returns
    -------
    Mesh
        ``vertices[:H]`` are the feature points (``feature_index = arange(H)``).
    """
    pts = np.asarray(points, np.float64)
    if pts.shape != (markup.size, 2) or not np.isfinite(pts).all():
        raise MeshingError(f"Delaunay needs {markup.size} finite points, got shape {pts.shape}")
    outline = np.asarray(markup.outline)
    segments = [np.c_[outline, np.roll(outline, -1)]]
    hole_seeds = []
    for name in holes:
        if name not in markup.holes:
            raise MeshingError(f"markup '{markup.name}' has no hole '{name}' "
                            f"(holes: {', '.join(markup.holes)})")
        ring = np.asarray(markup.holes[name])
        segments.append(np.c_[ring, np.roll(ring, -1)])
        hole_seeds.append(pts[ring].mean(axis=0))
    area = polygon_area(pts[outline]) - sum(polygon_area(pts[list(markup.holes[h])]) for h in holes)
    if area < 1.0:
        raise MeshingError("the feature points enclose no area (degenerate outline)")
    spec: dict[str, Any] = {"vertices": pts, "segments": np.concatenate(segments)}
    if hole_seeds:
        spec["holes"] = np.asarray(hole_seeds)
    if min_triangle_area > 0:
        target_vertices = int(max(min(target_vertices, area / (1.9 * min_triangle_area)), len(pts) + 10))
    max_area = area / (1.9 * target_vertices)
    for _ in range(3):
        result = triangle.triangulate(spec, f"pq{min_angle:g}a{max_area:.6f}Q")
        n = len(result["vertices"])
        if abs(n - target_vertices) <= 0.1 * target_vertices:
            break
        max_area *= n / target_vertices
    vertices = result["vertices"]
    if not np.allclose(vertices[: len(pts)], pts):
        raise MeshingError("Triangle reordered the feature points (duplicate points?)")
    tris = result["triangles"].astype(np.int32)
    flip = signed_areas(vertices, tris) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    seams = _seams(vertices, len(pts), np.concatenate(segments))
    return Mesh(vertices.astype(np.float32), tris, np.arange(len(pts), dtype=np.int64), *seams)


def _seams(vertices: np.ndarray, n_features: int,
           segments: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Locate the Steiner vertices Triangle put on the constraint segments."""
    extra = vertices[n_features:]
    a, b = vertices[segments[:, 0]], vertices[segments[:, 1]]
    ab = b - a
    t = ((extra[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab**2).sum(-1)[None]
    t = np.clip(t, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    dist = np.linalg.norm(extra[:, None, :] - closest, axis=-1)
    best = dist.argmin(axis=1)
    on_seam = dist[np.arange(len(extra)), best] < 1e-6 * max(1.0, float(np.abs(vertices).max()))
    rows = np.flatnonzero(on_seam)
    return (rows + n_features, segments[best[rows]].astype(np.int64), t[rows, best[rows]])


def repose(mesh: Mesh, points: np.ndarray) -> Mesh:
    """The same mesh (triangles, vertex identities) moved so its feature points are at ``points``.

    The other vertices follow by the harmonic deformation of SPEC eq. 9, so a
    re-detected face keeps the topology and the vertex numbering of the
    first one and ``capture.npz`` stays one ``(T, V, 2)`` array.
    """
    base = mesh.vertices.astype(np.float64)
    d = HarmonicSolver(mesh).displacement(np.asarray(points, np.float64) - base[mesh.feature_index])
    return Mesh((base + d).astype(np.float32), mesh.triangles, mesh.feature_index, mesh.seam_index,
                mesh.seam_ends, mesh.seam_t)
