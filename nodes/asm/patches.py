"""Two-dimensional profiles: normalised gradient patches around each landmark (Milborrow &
Nicolls 2008's extension of the ASM), searched over a 2D grid of offsets.

A patch of half-size h is sampled on a (2h + 3)² grid aligned with the face
(rotated by the pose angle), its central-difference gradients along the two
grid axes (2 · (2h + 1)² values) divided by the sum of their absolute values.
The model per landmark is the mean patch and a PCA of its covariance: the q
strongest directions with their variances and one variance for the rest, so
the Mahalanobis distance costs 2·(2h + 1)²·q per position instead of its square.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np
from nodeflow_capture.asm.profiles import parabola_shift


@lru_cache(maxsize=16)
def _grid(half: int) -> tuple[np.ndarray, np.ndarray]:
    """The (2·half + 1)² grid's offsets u (along a row) and v (down a column), float32."""
    t = np.arange(-half, half + 1, dtype=np.float32)
    return np.meshgrid(t, t)


def sample_grids(image: np.ndarray, points: np.ndarray, angle: float, half: int) -> np.ndarray:
    """(N, 2·half + 1, 2·half + 1) bilinear samples on face-aligned grids centred on the points.

    Row index runs along the face's "down" axis, column index along its "right" axis.
    """
    c, s = np.float32(np.cos(angle)), np.float32(np.sin(angle))
    u, v = _grid(half)
    dx, dy = c * u - s * v, s * u + c * v
    px = points[:, 0].astype(np.float32)[:, None, None] + dx
    py = points[:, 1].astype(np.float32)[:, None, None] + dy
    n, side = len(points), 2 * half + 1
    out = cv2.remap(image, px.reshape(n, -1), py.reshape(n, -1), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(n, side, side)


def gradient_patches(grids: np.ndarray, half: int) -> np.ndarray:
    """Sliding normalised gradient descriptors.

    Parameters
    ----------
    grids : (N, G, G) samples, G = 2·(half + reach + 1) + 1
    half : int
        Patch half-size h.

    Returns
    -------
    (N, W, W, D) descriptors for every window position, W = G - 2 - 2h, D = 2·(2h + 1)².
    """
    gx = 0.5 * (grids[:, 1:-1, 2:] - grids[:, 1:-1, :-2])
    gy = 0.5 * (grids[:, 2:, 1:-1] - grids[:, :-2, 1:-1])
    width = 2 * half + 1
    n = len(grids)
    if gx.shape[1] == width:  # one window position (a point's own descriptor): no sliding view
        desc = np.concatenate([gx.reshape(n, 1, 1, -1), gy.reshape(n, 1, 1, -1)], axis=3)
    else:
        wx = np.lib.stride_tricks.sliding_window_view(gx, (width, width), axis=(1, 2))
        wy = np.lib.stride_tricks.sliding_window_view(gy, (width, width), axis=(1, 2))
        w = wx.shape[1]
        desc = np.concatenate([wx.reshape(n, w, w, -1), wy.reshape(n, w, w, -1)], axis=3)
    return desc / (np.abs(desc).sum(axis=3, keepdims=True) + 1e-6)


def train_patch_model(descriptors: np.ndarray, components: int, ridge: float) -> dict[str, np.ndarray]:
    """Per-landmark PCA Mahalanobis model of training descriptors (S, N, D).

    Returns ``mean (N, D)``, ``basis (N, D, q)``, ``inv_var (N, q)`` and
    ``inv_rest (N,)`` (inverse of the mean variance outside the basis).
    """
    mean = descriptors.mean(axis=0)
    d = descriptors - mean
    cov = np.einsum("snp,snq->npq", d, d) / max(len(descriptors) - 1, 1)
    values, vectors = np.linalg.eigh(cov)
    values, vectors = values[:, ::-1], vectors[:, :, ::-1]
    floor = ridge * values.mean(axis=1, keepdims=True)
    kept = values[:, :components] + floor
    rest = values[:, components:].mean(axis=1) + floor[:, 0]
    return {"mean": mean, "basis": np.ascontiguousarray(vectors[:, :, :components]),
            "inv_var": 1.0 / kept, "inv_rest": 1.0 / rest}


def patch_costs(descriptors: np.ndarray, model: dict[str, np.ndarray]) -> np.ndarray:
    """(N, W, W) Mahalanobis distances of descriptors (N, W, W, D) to the landmark models."""
    n, w = descriptors.shape[:2]
    d = descriptors.reshape(n, w * w, -1) - model["mean"][:, None, :]
    proj = np.matmul(d, model["basis"])
    proj2 = proj * proj
    inside = np.einsum("nkq,nq->nk", proj2, model["inv_var"])
    rest = np.einsum("nkd,nkd->nk", d, d) - proj2.sum(axis=2)
    return (inside + rest * model["inv_rest"][:, None]).reshape(n, w, w)


def search_patches(image: np.ndarray, points: np.ndarray, angle: float, model: dict[str, np.ndarray],
                   half: int, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Best 2D offset of each landmark.

    Returns
    -------
    moves : (N, 2) image-axis displacement to the best position, px (sub-pixel)
    costs : (N, W, W) Mahalanobis distance at each grid offset, W = 2·reach + 1
    """
    grids = sample_grids(image, points, angle, half + reach + 1)
    costs = patch_costs(gradient_patches(grids, half), model)
    n, w = costs.shape[:2]
    flat = costs.reshape(n, -1).argmin(axis=1)
    row, col = np.divmod(flat, w)
    rows = np.arange(n)
    du = parabola_shift(costs[rows, row, np.clip(col - 1, 0, w - 1)], costs[rows, row, col],
                        costs[rows, row, np.clip(col + 1, 0, w - 1)], (col > 0) & (col < w - 1))
    dv = parabola_shift(costs[rows, np.clip(row - 1, 0, w - 1), col], costs[rows, row, col],
                        costs[rows, np.clip(row + 1, 0, w - 1), col], (row > 0) & (row < w - 1))
    u, v = col - reach + du, row - reach + dv
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * u - s * v, s * u + c * v], axis=1), costs

