"""Small vectorised geometry helpers shared by the mesh nodes: 2D areas, pinhole projection."""

from __future__ import annotations

import numpy as np


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def signed_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F,) signed triangle areas, px² (positive for counter-clockwise in (x, y))."""
    v = np.asarray(vertices, np.float64)
    x, y = v[:, 0], v[:, 1]
    i, j, k = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ax, ay = x.take(i), y.take(i)  # take: far fewer instructions than indexing for these sizes
    return 0.5 * ((x.take(j) - ax) * (y.take(k) - ay) - (y.take(j) - ay) * (x.take(k) - ax))


def project(k: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 2) pixels of camera-frame points (n, 3) by intrinsics ``k`` (3, 3) (integer = pixel centre)."""
    p = np.asarray(points, np.float64)
    return p[:, :2] / p[:, 2:3] @ k[:2, :2].T + k[:2, 2]


def project_with_jacobian(p: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (n, 2) of points (n, 3) by a (3, 4) projection matrix, and d(pixel)/d(point) (n, 2, 3)."""
    h = x @ p[:, :3].T + p[:, 3]
    z = h[:, 2:3]
    uv = h[:, :2] / z
    jac = (p[None, :2, :3] - uv[:, :, None] * p[None, 2:3, :3]) / z[:, :, None]
    return uv, jac


def rms_radius(points: np.ndarray) -> float:
    """Root-mean-square distance of (N, 2) points from their centroid, px (the size of a face's points)."""
    p = np.asarray(points, np.float64)
    return float(np.sqrt(((p - p.sum(axis=0) / len(p)) ** 2).sum(axis=1).sum() / len(p)))


def median_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Median distance between corresponding (N, 2) points, px (robust to a few that are far off)."""
    return float(np.median(np.linalg.norm(np.asarray(a, np.float64) - b, axis=1)))
