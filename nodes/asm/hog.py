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
    """Sampling offsets u, v (G, G) of one grid (G = S + 2, S = cell·cells) and the first bin slot
    (n, L) of each position of the grids' flat span of interior pixels.

    The span runs from the grid's pixel [1, 1] to [S, S] in row-major order (L = (S − 1)·G + S), so
    each row's first and last pixel in between lie in it too; their slot is past the histograms
    (a bin slot beyond ``n·cells²·bins`` that is dropped).
    """
    side = cell * cells
    g = side + 2
    t = np.arange(g, dtype=np.float32) - np.float32((side + 1) / 2)
    u, v = np.meshgrid(t, t)
    row, col = np.divmod(g + 1 + np.arange((side - 1) * g + side), g)
    cell_index = ((row - 1) // cell) * cells + np.minimum(np.maximum(col - 1, 0), side - 1) // cell
    slots = (np.arange(n)[:, None] * (cells * cells) + cell_index) * bins
    slots[:, (col < 1) | (col > side)] = n * cells * cells * bins
    return u, v, slots.astype(np.intp)


@lru_cache(maxsize=4)
def _wraps(bins: int) -> tuple[np.ndarray, np.ndarray]:
    """(bins + 1,) each orientation slot's bin and the next bin round the circle (slot ``bins``: 2π)."""
    slots = np.arange(bins + 1) % bins
    return slots, (slots + 1) % bins


def landmark_hog(image: np.ndarray, points: np.ndarray, angle: float, cell: int, cells: int = 3,
                 bins: int = 8) -> np.ndarray:
    """(N, cells·cells·bins) float32 descriptors of ``points`` (N, 2) in ``image`` (H, W) float32."""
    g = cell * cells + 2
    n = len(points)
    u, v, base = _layout(n, cell, cells, bins)
    c, s = np.float32(np.cos(angle)), np.float32(np.sin(angle))
    px = points[:, 0].astype(np.float32)[:, None] + (c * u - s * v).reshape(1, -1)
    py = points[:, 1].astype(np.float32)[:, None] + (s * u + c * v).reshape(1, -1)
    grids = cv2.remap(image, px, py, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)  # (n, G·G)
    # central differences over the flat span (long contiguous rows instead of (n, S, S) strided views)
    first, span = g + 1, base.shape[1]
    gu = grids[:, first + 1:first + 1 + span] - grids[:, first - 1:first - 1 + span]
    gv = grids[:, first + g:first + g + span] - grids[:, first - g:first - g + span]
    mag, theta = cv2.cartToPolar(gu, gv)
    pos = theta * np.float32(bins / (2 * np.pi))
    floor = np.floor(pos)
    upper = (pos - floor) * mag  # the vote of the next bin; the rest goes to this one
    bin_of, next_of = _wraps(bins)
    slot = floor.astype(np.intp)
    size = n * cells * cells * bins
    hist = (np.bincount((base + bin_of.take(slot)).ravel(), (mag - upper).ravel(), minlength=size + bins)
            + np.bincount((base + next_of.take(slot)).ravel(), upper.ravel(), minlength=size + bins))[:size]
    hist = hist.astype(np.float32).reshape(n, -1)
    hist /= np.sqrt((hist * hist).sum(axis=1, keepdims=True)) + 1e-6  # each row's L2 norm
    np.minimum(hist, 0.2, out=hist)
    hist /= np.sqrt((hist * hist).sum(axis=1, keepdims=True)) + 1e-6
    return hist
