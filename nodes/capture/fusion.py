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
                   trust: np.ndarray, rate: float, gain: complex | None = None) -> np.ndarray:
    """(H,) complex: the running mean offset of ``estimate`` from ``points`` (both (H, 2), px) in the
    frame of ``shape`` (H, 2), moved towards this frame's offset by ``rate`` times ``trust`` (H,) 0..1
    (an exponential moving average per point; an untrusted point keeps its mean). ``gain``:
    :func:`similarity_gain` of ``points`` and ``shape``, when known."""
    k = similarity_gain(points, shape) if gain is None else gain
    offset = k * ((estimate - points) @ np.array([1.0, 1j]))
    return mean + rate * np.asarray(trust, np.float64) * (offset - mean)


def offsets_at(mean: np.ndarray, points: np.ndarray, shape: np.ndarray, gain: complex | None = None
               ) -> np.ndarray:
    """(H, 2) px: the mean offsets (H,) complex of :func:`update_offsets`, turned and scaled back to
    the frame of ``points`` (H, 2); ``gain`` as there."""
    back = mean / (similarity_gain(points, shape) if gain is None else gain)
    return np.column_stack([back.real, back.imag])


def fuse(mean: np.ndarray, points: np.ndarray, estimate: np.ndarray | None, shape: np.ndarray,
         trust: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """One frame of the fusion: the mean offsets (H,) complex with ``estimate`` (H, 2) taken in
    (:func:`update_offsets`; None: kept) and their (H, 2) px offsets at ``points``
    (:func:`offsets_at`), from one similarity fit."""
    gain = similarity_gain(points, shape)
    if estimate is not None:
        mean = update_offsets(mean, points, estimate, shape, trust, rate, gain)
    return mean, offsets_at(mean, points, shape, gain)


def trust(n: int, confidence: np.ndarray | None = None, visibility: np.ndarray | None = None,
          covered_below: float = 0.25) -> np.ndarray:
    """(n,) 0..1: how much each point's estimate is taken in — its ``confidence`` (n,), times its
    ``visibility`` (n,) over ``covered_below`` (a covered point's estimate is a guess), each clipped
    to 0..1 and 1 where not given or of another length."""
    out = np.ones(n)
    if confidence is not None and len(confidence) == n:
        out *= np.clip(np.asarray(confidence, np.float64), 0.0, 1.0)
    if visibility is not None and len(visibility) == n:
        out *= np.clip(np.asarray(visibility, np.float64) / covered_below, 0.0, 1.0)
    return out
