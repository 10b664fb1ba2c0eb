"""Small vectorised 2D geometry helpers shared by the mesh nodes."""

from __future__ import annotations

import numpy as np


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def signed_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F,) signed triangle areas, px² (positive for counter-clockwise in (x, y))."""
    v = np.asarray(vertices, np.float64)
    a, b, c = v[triangles[:, 0]], v[triangles[:, 1]], v[triangles[:, 2]]
    return 0.5 * cross2(b - a, c - a)
