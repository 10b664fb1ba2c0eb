"""Low-frequency fusion of the tracked feature points with the per-frame landmark estimate.

The mesh tracker follows the skin: frame to frame its feature vertices move
smoothly and stay on the same skin, but where they sit on it is the first
frame's landmark fit (or a re-detection's), whose error every later frame
keeps. The per-frame landmark estimate (LandmarkAnchor) has no such lasting
error, but jitters. Their offset, expressed in the face's own frame (a
similarity fit of the feature vertices to the mesh's reference shape, so it
turns and scales with the head) and averaged over time, is the tracked
points' lasting error: adding it back keeps the tracker's smooth motion and
the estimate's placement — a complementary filter, the tracker's high
frequencies and the estimate's low ones.
"""

from __future__ import annotations

import numpy as np


def similarity_gain(points: np.ndarray, shape: np.ndarray) -> complex:
    """The complex gain ``k`` of the least-squares similarity from (H, 2) ``points`` to ``shape``.

    An offset ``o`` (px, as ``x + iy``) at the points is ``k · o`` in the
    shape's frame: ``|k|`` undoes the face's scale, ``arg k`` its roll.
    """
    a = points - points.mean(axis=0)
    b = shape - shape.mean(axis=0)
    za, zb = a[:, 0] + 1j * a[:, 1], b[:, 0] + 1j * b[:, 1]
    return complex(np.vdot(za, zb) / max(float(np.vdot(za, za).real), 1e-12))


def update_offsets(mean: np.ndarray, points: np.ndarray, estimate: np.ndarray, shape: np.ndarray,
                   trust: np.ndarray, rate: float) -> np.ndarray:
    """(H,) complex: the running mean offset of ``estimate`` from ``points`` (both (H, 2), px) in the
    frame of ``shape`` (H, 2), moved towards this frame's offset by ``rate`` times ``trust`` (H,) 0..1
    (an exponential moving average per point; an untrusted point keeps its mean)."""
    k = similarity_gain(points, shape)
    offset = k * ((estimate - points) @ np.array([1.0, 1j]))
    return mean + rate * np.asarray(trust, np.float64) * (offset - mean)


def offsets_at(mean: np.ndarray, points: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """(H, 2) px: the mean offsets (H,) complex of :func:`update_offsets`, turned and scaled back to
    the frame of ``points`` (H, 2)."""
    back = mean / similarity_gain(points, shape)
    return np.c_[back.real, back.imag]
