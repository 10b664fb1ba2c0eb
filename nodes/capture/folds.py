"""Mesh integrity: folded (inverted) triangles, and vertex steps limited so that none folds.

A triangle is folded when its signed area, taken with the orientation it
has on the reference frame, falls below ``min_ratio`` times its reference
area (0: inverted or degenerate). :func:`limit_step` shortens the step of
the vertices of the triangles a step would fold — halving, then stopping
them — so that a fold-free mesh stays fold-free: the orientation-preserving
constraint of the mesh tracker.
"""

from __future__ import annotations

import numpy as np
from nodeflow_capture.geometry import signed_areas


def folded(vertices: np.ndarray, triangles: np.ndarray, reference_areas: np.ndarray,
           min_ratio: float = 0.0) -> np.ndarray:
    """(F,) bool: triangles whose area (reference orientation) is at most ``min_ratio`` × the reference's.

    Parameters
    ----------
    vertices : ndarray, (V, 2)
        Positions, px.
    triangles : ndarray, (F, 3)
    reference_areas : ndarray, (F,)
        Signed areas on the reference frame, px² (their sign is the orientation).
    """
    area = signed_areas(vertices, triangles) * np.sign(reference_areas)
    return area <= min_ratio * np.abs(reference_areas)


def limit_step(x: np.ndarray, step: np.ndarray, triangles: np.ndarray, reference_areas: np.ndarray,
               min_ratio: float = 0.0, halvings: int = 4) -> np.ndarray:
    """(V, 2) the step, shortened per vertex so that ``x + step`` folds no triangle that ``x`` does not.

    The vertices of triangles the step would fold have their step halved, up
    to ``halvings`` times, then set to zero; repeated until nothing new
    folds (vectorised over triangles; a few passes).
    """
    already = folded(x, triangles, reference_areas, min_ratio)
    scale = np.ones(len(x))
    for attempt in range(halvings + len(x)):
        trial = x + step if attempt == 0 else x + scale[:, None] * step  # the whole step first
        bad = folded(trial, triangles, reference_areas, min_ratio) & ~already
        if not bad.any():
            break
        corners = np.unique(triangles[bad])
        scale[corners] = 0.5 * scale[corners] if attempt < halvings else 0.0
    return scale[:, None] * step
