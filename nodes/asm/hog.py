"""Histograms of oriented gradients around landmarks, on face-aligned grids.

Each landmark gets a ``cells`` x ``cells`` grid of square cells of ``cell``
pixels (of its pyramid level), rotated with the face; per cell, gradient
magnitudes voted into ``bins`` signed orientations relative to the face's
angle (linear interpolation between the two nearest bins). Each landmark's
histogram is L2-normalised, clipped at 0.2 and renormalised (as in SIFT).
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np


@lru_cache(maxsize=32)
def _layout(n: int, cell: int, cells: int, bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampling offsets u, v (S+2, S+2) of one grid (S = cell·cells) and each pixel's first bin slot."""
    side = cell * cells
    t = np.arange(side + 2, dtype=np.float32) - np.float32((side + 1) / 2)
    u, v = np.meshgrid(t, t)
    row = np.arange(side) // cell
    cell_index = (np.arange(n)[:, None, None] * cells + row[None, :, None]) * cells + row[None, None, :]
    return u, v, (cell_index * bins).astype(np.intp)


@lru_cache(maxsize=4)
def _wraps(bins: int) -> tuple[np.ndarray, np.ndarray]:
    """(bins + 1,) each orientation slot's bin and the next bin round the circle (slot ``bins``: 2π)."""
    slots = np.arange(bins + 1) % bins
    return slots, (slots + 1) % bins


def landmark_hog(image: np.ndarray, points: np.ndarray, angle: float, cell: int, cells: int = 3,
                 bins: int = 8) -> np.ndarray:
    """(N, cells·cells·bins) float32 descriptors of ``points`` (N, 2) in ``image`` (H, W) float32."""
    side = cell * cells
    n = len(points)
    u, v, base = _layout(n, cell, cells, bins)
    c, s = np.float32(np.cos(angle)), np.float32(np.sin(angle))
    px = points[:, 0].astype(np.float32)[:, None, None] + (c * u - s * v)
    py = points[:, 1].astype(np.float32)[:, None, None] + (s * u + c * v)
    g = cv2.remap(image, px.reshape(n, -1), py.reshape(n, -1), cv2.INTER_LINEAR,
                  borderMode=cv2.BORDER_REPLICATE).reshape(n, side + 2, side + 2)
    gu = g[:, 1:-1, 2:] - g[:, 1:-1, :-2]
    gv = g[:, 2:, 1:-1] - g[:, :-2, 1:-1]
    mag, theta = cv2.cartToPolar(gu.reshape(n, -1), gv.reshape(n, -1))
    pos = theta.reshape(gu.shape) * np.float32(bins / (2 * np.pi))
    floor = np.floor(pos)
    upper = (pos - floor) * mag.reshape(gu.shape)  # the vote of the next bin; the rest goes to this one
    bin_of, next_of = _wraps(bins)
    slot = floor.astype(np.intp)
    low = bin_of.take(slot)  # theta rounded up to 2π is bin 0
    high = next_of.take(slot)
    size = n * cells * cells * bins
    hist = (np.bincount((base + low).ravel(), (mag.reshape(gu.shape) - upper).ravel(), minlength=size)
            + np.bincount((base + high).ravel(), upper.ravel(), minlength=size))
    hist = hist.astype(np.float32).reshape(n, -1)
    hist /= np.sqrt((hist * hist).sum(axis=1, keepdims=True)) + 1e-6  # each row's L2 norm
    np.minimum(hist, 0.2, out=hist)
    hist /= np.sqrt((hist * hist).sum(axis=1, keepdims=True)) + 1e-6
    return hist
