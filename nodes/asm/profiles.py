"""Gray-level derivative profiles along contour normals, and their Mahalanobis models.

A profile of half-length k at a landmark samples the image at 2k + 3 points
one pixel apart along the normal (bilinear), takes central differences
(2k + 1 values) and divides by the sum of their absolute values, so that a
uniform brightness or contrast change leaves it unchanged.
"""

from __future__ import annotations

import cv2
import numpy as np


def sample_along_normals(image: np.ndarray, points: np.ndarray, normals: np.ndarray,
                         half: int) -> np.ndarray:
    """(N, 2·half + 1) bilinear samples of ``image`` at points + t·normals, t = -half..half px."""
    t = np.arange(-half, half + 1, dtype=np.float32)
    coords = points[:, None, :].astype(np.float32) + t[None, :, None] * normals[:, None, :].astype(np.float32)
    return cv2.remap(image, coords[..., 0], coords[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def normalised_derivatives(samples: np.ndarray, width: int) -> np.ndarray:
    """Sliding normalised derivative profiles.

    Parameters
    ----------
    samples : (N, S) intensities along the normals
    width : int
        Profile length 2k + 1.

    Returns
    -------
    (N, S - 1 - width, width) profiles, one per window position.
    """
    deriv = 0.5 * (samples[:, 2:] - samples[:, :-2])
    windows = np.lib.stride_tricks.sliding_window_view(deriv, width, axis=1)
    return windows / (np.abs(windows).sum(axis=2, keepdims=True) + 1e-6)


def profiles_at(image: np.ndarray, points: np.ndarray, normals: np.ndarray, half: int) -> np.ndarray:
    """(N, 2k + 1) normalised derivative profiles centred on the points (k = ``half``)."""
    samples = sample_along_normals(image, points, normals, half + 1)
    return normalised_derivatives(samples, 2 * half + 1)[:, 0]


def mahalanobis(profiles: np.ndarray, mean: np.ndarray, inv_cov: np.ndarray) -> np.ndarray:
    """(N, W) Mahalanobis distances of profiles (N, W, P) to per-landmark models (N, P), (N, P, P)."""
    d = profiles - mean[:, None, :]
    return np.einsum("nwp,npq,nwq->nw", d, inv_cov, d, optimize=True)


def search_offsets(image: np.ndarray, points: np.ndarray, normals: np.ndarray, mean: np.ndarray,
                   inv_cov: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """Best offset of each landmark along its normal.

    Parameters
    ----------
    image : (H, W) float32
    points, normals : (N, 2)
    mean, inv_cov : (N, P), (N, P, P) profile model, P = 2k + 1
    reach : int
        Offsets -reach..reach px are tried.

    Returns
    -------
    offsets : (N,) int, px along the normal
    costs : (N, 2·reach + 1) Mahalanobis distance at each offset
    """
    half = (mean.shape[1] - 1) // 2
    samples = sample_along_normals(image, points, normals, half + reach + 1)
    costs = mahalanobis(normalised_derivatives(samples, mean.shape[1]), mean, inv_cov)
    return np.argmin(costs, axis=1) - reach, costs


def parabola_shift(left: np.ndarray, mid: np.ndarray, right: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Sub-pixel shift (within ±0.5) of a minimum from the costs at it and its two neighbours.

    ``inner`` marks minima that have both neighbours (elsewhere the shift is 0).
    """
    denom = left - 2 * mid + right
    shift = np.where(inner & (denom > 1e-12), 0.5 * (left - right) / np.maximum(denom, 1e-12), 0.0)
    return np.clip(shift, -0.5, 0.5)


def subpixel_argmin(costs: np.ndarray) -> np.ndarray:
    """(N,) position of each row's minimum of ``costs`` (N, W), refined by a parabola."""
    best = np.argmin(costs, axis=1)
    rows, last = np.arange(len(costs)), costs.shape[1] - 1
    return best + parabola_shift(costs[rows, np.maximum(best - 1, 0)], costs[rows, best],
                                 costs[rows, np.minimum(best + 1, last)], (best > 0) & (best < last))


def train_profile_model(profiles: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean (N, P) and regularised inverse covariance (N, P, P) of training profiles (S, N, P).

    ``ridge`` is added to the covariance's diagonal as a share of its mean variance.
    """
    mean = profiles.mean(axis=0)
    d = profiles - mean
    cov = np.einsum("snp,snq->npq", d, d) / max(len(profiles) - 1, 1)
    p = cov.shape[1]
    scale = np.trace(cov, axis1=1, axis2=2) / p
    cov += ridge * scale[:, None, None] * np.eye(p)
    return mean, np.linalg.inv(cov)
