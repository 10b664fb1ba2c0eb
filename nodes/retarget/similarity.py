"""Similarity transforms (rotation, uniform scale, translation) in 2D or 3D, as homogeneous matrices.

Used to separate the head's motion from the expression: the similarity that
best maps the first-frame stable points onto this frame's (least squares,
Umeyama 1991) is the head motion; what is left is the expression.
"""

from __future__ import annotations

import numpy as np


def fit_similarity(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(d + 1, d + 1) similarity M minimising Σ ‖M(source_i) − target_i‖² (points (n, d), n ≥ 2).

    A reflection is never returned: the rotation has determinant +1.
    """
    x = np.asarray(source, np.float64)
    y = np.asarray(target, np.float64)
    d = x.shape[1]
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    u, sv, vt = np.linalg.svd(yc.T @ xc / len(x))
    flip = np.ones(d)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        flip[-1] = -1.0
    rotation = (u * flip) @ vt
    spread = np.mean(np.sum(xc**2, axis=1))
    scale = float(np.sum(sv * flip) / spread) if spread > 0 else 1.0
    out = np.eye(d + 1)
    out[:d, :d] = scale * rotation
    out[:d, d] = my - scale * rotation @ mx
    return out


def apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (n, d) transformed by a (d + 1, d + 1) homogeneous matrix."""
    d = matrix.shape[0] - 1
    return np.asarray(points, np.float64) @ matrix[:d, :d].T + matrix[:d, d]


def about(matrix: np.ndarray, centre: np.ndarray, new_centre: np.ndarray,
          translation_scale: float) -> np.ndarray:
    """The same rotation and scale about ``new_centre``, its translation of ``centre`` scaled.

    Transfers a head motion measured around the source face (centre ``centre``)
    to a target face around ``new_centre`` whose units are
    ``translation_scale`` times the source's.
    """
    d = matrix.shape[0] - 1
    linear = matrix[:d, :d]
    moved = apply(matrix, centre[None])[0] - centre
    out = np.eye(d + 1)
    out[:d, :d] = linear
    out[:d, d] = new_centre - linear @ new_centre + translation_scale * moved
    return out


def lift_planar(matrix: np.ndarray) -> np.ndarray:
    """A 2D similarity (3, 3) of the x-y plane as a 3D one (4, 4): a rotation about z, z scaled alike."""
    out = np.eye(4)
    out[:2, :2] = matrix[:2, :2]
    out[:2, 3] = matrix[:2, 2]
    out[2, 2] = np.sqrt(abs(np.linalg.det(matrix[:2, :2])))
    return out
