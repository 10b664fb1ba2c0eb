"""CONDENSATION per feature point (SPEC §2.1; Isard & Blake 1998), vectorised over points and particles.

State per point: position and velocity; dynamics: constant velocity plus
Gaussian noise; observation: the template's normalised cross-correlation at
each particle (a bilinear lookup in one ``cv2.matchTemplate`` map per point)
times a Gaussian around the LK measurement; estimate: the weighted mean;
systematic resampling when the effective sample size drops.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field


@dataclass
class ParticleState:
    """Particles of every point.

    Attributes
    ----------
    particles : ndarray, (H, P, 4) float64
        x, y (px) and vx, vy (px/frame) of each particle.
    weights : ndarray, (H, P) float64
        Normalised per point.
    templates : ndarray, (H, S, S) float32
        Appearance template of each point (gray levels).
    """

    particles: np.ndarray
    weights: np.ndarray
    templates: np.ndarray


class PFParams(BaseModel):
    """Parameters of the per-point CONDENSATION filter."""

    model_config = ConfigDict(extra="forbid")
    particles: int = Field(100, ge=4, le=10000, description="particles per point")
    position_noise: float = Field(0.6, ge=0, description="dynamics noise on position, px/frame")
    velocity_noise: float = Field(0.4, ge=0, description="dynamics noise on velocity, px/frame²")
    template_size: int = Field(11, ge=3, description="appearance template side, px (odd)")
    search_radius: int = Field(8, ge=1, description="NCC search window half-size, px")
    sharpness: float = Field(60.0, ge=0, description="appearance likelihood exp(k·(ncc−1)), k")
    measurement_sigma: float = Field(0.7, gt=0, description="LK measurement sigma at confidence 1, px")
    resample_threshold: float = Field(0.5, gt=0, le=1, description="resample when ESS < share·P")
    velocity_damping: float = Field(1.0, ge=0, le=1, description="share of the velocity kept per frame")
    template_update: float = Field(0.0, ge=0, le=1, description="blend of the current patch into the "
                                   "template per frame (0: the first frame's appearance)")
    seed: int = Field(0, description="random seed (the filter is deterministic given it)")


def patches(gray: np.ndarray, centres: np.ndarray, size: int) -> np.ndarray:
    """(N, size, size) float32 sub-pixel patches centred at (N, 2) points (border replicated)."""
    return np.stack([cv2.getRectSubPix(gray, (size, size), (float(x), float(y)))
                     for x, y in centres])


def ncc_maps(gray: np.ndarray, templates: np.ndarray, centres: np.ndarray,
             radius: int) -> tuple[np.ndarray, np.ndarray]:
    """One NCC map per point around integer ``centres``.

    Returns (maps (N, 2r+1, 2r+1) float32, origins (N, 2) float64: the image
    position of map element [0, 0]).
    """
    size = templates.shape[1]
    side = 2 * radius + size
    rounded = np.rint(centres)
    origin = rounded.astype(np.float64) - radius
    corner = rounded.astype(np.intp) - side // 2
    h, w = gray.shape
    inside = (corner >= 0).all(axis=1) & (corner[:, 0] + side <= w) & (corner[:, 1] + side <= h)
    maps = np.empty((len(centres), 2 * radius + 1, 2 * radius + 1), np.float32)
    for i, (tpl, (x, y), whole, centre) in enumerate(zip(templates, corner.tolist(), inside.tolist(),
                                                         rounded.tolist(), strict=True)):
        region = (gray[y:y + side, x:x + side] if whole
                  else cv2.getRectSubPix(gray, (side, side), tuple(centre)))
        cv2.matchTemplate(region, tpl, cv2.TM_CCOEFF_NORMED, result=maps[i])
    return np.nan_to_num(maps, copy=False, nan=0.0), origin


def lookup(maps: np.ndarray, origin: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear lookup of (N, P, 2) image positions in (N, M, M) maps → (N, P)."""
    m = maps.shape[1]
    local = np.empty(xy.shape)  # xy − origin a coordinate at a time (a length-2 inner axis is slow)
    np.subtract(xy[..., 0], origin[:, None, 0], out=local[..., 0])
    np.subtract(xy[..., 1], origin[:, None, 1], out=local[..., 1])
    np.minimum(np.maximum(local, 0, out=local), m - 1 - 1e-6, out=local)
    x0 = np.floor(local[..., 0])
    y0 = np.floor(local[..., 1])
    fx, fy = local[..., 0] - x0, local[..., 1] - y0
    first = (y0 * m + x0).astype(np.intp)  # whole numbers: exact in floating point
    first += (np.arange(len(maps)) * (m * m))[:, None]
    flat = maps.ravel()
    gx, gy = 1 - fx, 1 - fy
    return (gx * gy * flat.take(first) + fx * gy * flat.take(first + 1)
            + gx * fy * flat.take(first + m) + fx * fy * flat.take(first + m + 1))


def _weighted_mean(weights: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(H, 2) Σ_p w_hp · xy_hp of normalised weights (H, P) and positions (H, P, 2): one coordinate at a
    time (an einsum over the length-2 axis of the strided positions is three times slower)."""
    out = np.empty((len(xy), 2))
    out[:, 0] = np.einsum("hp,hp->h", weights, xy[..., 0])
    out[:, 1] = np.einsum("hp,hp->h", weights, xy[..., 1])
    return out


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, P) weights → (N, P) indices of the particles to keep (systematic resampling)."""
    n, p = weights.shape
    cdf = np.cumsum(weights, axis=1)
    cdf[:, -1] = 1.0
    u = (rng.random((n, 1)) + np.arange(p)[None]) / p
    offsets = np.arange(n)[:, None]
    idx = np.searchsorted((cdf + offsets).ravel(), (u + offsets).ravel())
    return np.minimum(np.maximum((idx - (offsets * p).ravel().repeat(p)).reshape(n, p), 0), p - 1)


def start_state(gray: np.ndarray, points: np.ndarray, params: PFParams,
                rng: np.random.Generator) -> ParticleState:
    """Particles scattered around (H, 2) points (px), uniform weights, templates cut from ``gray``."""
    pts = np.asarray(points, np.float64)
    particles = np.zeros((len(pts), params.particles, 4))
    particles[..., :2] = pts[:, None] + rng.normal(0, params.position_noise, (len(pts), params.particles, 2))
    weights = np.full((len(pts), params.particles), 1.0 / params.particles)
    return ParticleState(particles, weights, patches(gray, pts, params.template_size))


def filter_step(state: ParticleState, gray: np.ndarray, measurement: np.ndarray,
                confidence: np.ndarray | None, params: PFParams,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, ParticleState]:
    """One predict–weigh–resample step.

    Parameters
    ----------
    state : ParticleState
        The previous frame's particles (H points, P particles).
    gray : ndarray, (H_img, W_img) float32
        This frame, gray levels.
    measurement : ndarray, (H, 2)
        The LK points of this frame, px.
    confidence : ndarray, (H,) or None
        LK confidence in [0, 1]; the measurement's σ grows as 1/√confidence.

    Returns
    -------
    estimate : ndarray, (H, 2) float64
        Weighted mean position, px.
    match : ndarray, (H,) float64
        Template NCC at the estimate.
    state : ParticleState
        The new state.
    """
    p = params
    h, n = state.particles.shape[:2]
    noise = rng.standard_normal((h, n, 4))
    noise *= np.array([p.position_noise, p.position_noise, p.velocity_noise, p.velocity_noise])
    parts = state.particles * np.array([1.0, 1.0, p.velocity_damping, p.velocity_damping]) \
        if p.velocity_damping != 1.0 else state.particles.copy()
    motion = parts.view(np.complex128)  # (H, P, 2): x + iy and vx + i vy, so x += vx, y += vy is one add
    motion[..., 0] += motion[..., 1]
    parts += noise
    xy = parts[..., :2]
    z = np.asarray(measurement, np.float64)
    conf = np.ones(h) if confidence is None else np.clip(np.asarray(confidence, np.float64), 0.02, 1)
    sigma = p.measurement_sigma / np.sqrt(conf)
    prior = _weighted_mean(state.weights, xy)
    maps, origin = ncc_maps(gray, state.templates, prior, p.search_radius)
    ncc = lookup(maps, origin, xy)
    dx, dy = xy[..., 0] - z[:, None, 0], xy[..., 1] - z[:, None, 1]
    d2 = dx * dx + dy * dy
    log_w = np.log(state.weights + 1e-300) + p.sharpness * (ncc - 1) - (0.5 / sigma[:, None] ** 2) * d2
    log_w -= log_w.max(axis=1, keepdims=True)
    w = np.exp(log_w)
    w /= w.sum(axis=1, keepdims=True)
    estimate = _weighted_mean(w, xy)
    ess = 1.0 / np.einsum("hp,hp->h", w, w)
    low = ess < p.resample_threshold * n
    if low.any():
        rows = np.flatnonzero(low)
        kept = (rows[:, None] * n + systematic_resample(w[rows], rng)).ravel()
        parts[rows] = parts.reshape(h * n, 4).take(kept, axis=0).reshape(len(rows), n, 4)
        w[rows] = 1.0 / n
    match = lookup(maps, origin, estimate[:, None])[:, 0]
    templates = state.templates
    if p.template_update > 0:
        current = patches(gray, estimate, p.template_size)
        templates = ((1 - p.template_update) * templates + p.template_update * current).astype(np.float32)
    return estimate, match, ParticleState(parts, w, templates)
