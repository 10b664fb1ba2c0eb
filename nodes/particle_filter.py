"""ParticleFilter: CONDENSATION per feature point to stabilise LK (SPEC §2.1; Isard & Blake 1998).

State per point: position and velocity; dynamics: constant velocity plus
Gaussian noise; observation: the normalised cross-correlation of the point's
template with the frame at each particle (one ``cv2.matchTemplate`` map per
point over its search window, then every particle's likelihood is a bilinear
lookup in that map) times a Gaussian around the LK measurement whose width
grows as LK's confidence falls; estimate: the weighted mean; systematic
resampling when the effective sample size drops below a share of the
particles. Vectorised over points and particles (no loop per particle).

The filter state (particles, weights, templates) is an output fed back
through a back edge, so it is visible, and reset by giving no previous state:

YAML::

    pf:
      type: ParticleFilter
      inputs: {frame: src.frame, measurement: lk.points, confidence: lk.confidence,
               state: pf.state@prev, init: init.points}
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.types import CONFIDENCE, FRAME, POINTS, Frame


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
    origin = np.rint(centres).astype(np.float64) - radius
    maps = np.empty((len(centres), 2 * radius + 1, 2 * radius + 1), np.float32)
    for i, (c, tpl) in enumerate(zip(np.rint(centres), templates, strict=True)):
        region = cv2.getRectSubPix(gray, (side, side), (float(c[0]), float(c[1])))
        maps[i] = cv2.matchTemplate(region, tpl, cv2.TM_CCOEFF_NORMED)
    return np.nan_to_num(maps, nan=0.0), origin


def lookup(maps: np.ndarray, origin: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear lookup of (N, P, 2) image positions in (N, M, M) maps → (N, P)."""
    m = maps.shape[1]
    local = np.clip(xy - origin[:, None, :], 0, m - 1 - 1e-6)
    x0 = np.floor(local[..., 0]).astype(np.intp)
    y0 = np.floor(local[..., 1]).astype(np.intp)
    fx, fy = local[..., 0] - x0, local[..., 1] - y0
    n = np.arange(len(maps))[:, None]
    return ((1 - fx) * (1 - fy) * maps[n, y0, x0] + fx * (1 - fy) * maps[n, y0, x0 + 1]
            + (1 - fx) * fy * maps[n, y0 + 1, x0] + fx * fy * maps[n, y0 + 1, x0 + 1])


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, P) weights → (N, P) indices of the particles to keep (systematic resampling)."""
    n, p = weights.shape
    cdf = np.cumsum(weights, axis=1)
    cdf[:, -1] = 1.0
    u = (rng.random((n, 1)) + np.arange(p)[None]) / p
    offsets = np.arange(n)[:, None]
    idx = np.searchsorted((cdf + offsets).ravel(), (u + offsets).ravel())
    return (idx - (offsets * p).ravel().repeat(p)).reshape(n, p).clip(0, p - 1)


class ParticleFilter(Node):
    """CONDENSATION per feature point: LK measurement × template NCC, weighted-mean estimate."""

    Params = PFParams

    frame = Input(FRAME, description="this frame")
    measurement = Input(POINTS, description="LK points this frame, px")
    confidence = Input(CONFIDENCE, optional=True, description="LK confidence, 0..1")
    state = Input(Value(ParticleState), optional=True, description="previous state (back edge)")
    init = Input(POINTS, optional=True, description="restart the filter at these points")
    points = Output(POINTS, description="filtered points, px")
    point_confidence = Output(CONFIDENCE, description="appearance match at the estimate, 0..1")
    state_out = Output(Value(ParticleState), description="the state to feed back")

    def open(self) -> None:
        self._rng = np.random.default_rng(self.params.seed)

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.params.seed)

    def _start(self, frame: Frame, points: np.ndarray) -> dict[str, Any]:
        p = self.params
        pts = np.asarray(points, np.float64)
        particles = np.zeros((len(pts), p.particles, 4))
        particles[..., :2] = pts[:, None] + self._rng.normal(0, p.position_noise, (len(pts), p.particles, 2))
        weights = np.full((len(pts), p.particles), 1.0 / p.particles)
        state = ParticleState(particles, weights, patches(frame.gray, pts, p.template_size))
        return {"points": pts.astype(np.float32), "point_confidence": np.ones(len(pts), np.float32),
                "state_out": state}

    def process(self, timestamp: int, frame: Frame, measurement: np.ndarray,
                confidence: np.ndarray | None = None, state: ParticleState | None = None,
                init: np.ndarray | None = None) -> dict[str, Any]:
        if init is not None or state is None or len(state.particles) != len(measurement):
            return self._start(frame, measurement if init is None else init)
        p = self.params
        h, n = state.particles.shape[:2]
        parts = state.particles.copy()
        parts[..., 2:] *= p.velocity_damping
        parts[..., :2] += parts[..., 2:] + self._rng.normal(0, p.position_noise, (h, n, 2))
        parts[..., 2:] += self._rng.normal(0, p.velocity_noise, (h, n, 2))
        z = np.asarray(measurement, np.float64)
        conf = np.ones(h) if confidence is None else np.clip(np.asarray(confidence, np.float64), 0.02, 1)
        sigma = p.measurement_sigma / np.sqrt(conf)
        prior = (state.weights[..., None] * parts[..., :2]).sum(axis=1)
        maps, origin = ncc_maps(frame.gray, state.templates, prior, p.search_radius)
        ncc = lookup(maps, origin, parts[..., :2])
        d2 = ((parts[..., :2] - z[:, None]) ** 2).sum(-1)
        log_w = np.log(state.weights + 1e-300) + p.sharpness * (ncc - 1) - 0.5 * d2 / sigma[:, None] ** 2
        log_w -= log_w.max(axis=1, keepdims=True)
        w = np.exp(log_w)
        w /= w.sum(axis=1, keepdims=True)
        estimate = (w[..., None] * parts[..., :2]).sum(axis=1)
        ess = 1.0 / (w**2).sum(axis=1)
        low = ess < p.resample_threshold * n
        if low.any():
            idx = systematic_resample(w[low], self._rng)
            parts[low] = np.take_along_axis(parts[low], idx[..., None], axis=1)
            w[low] = 1.0 / n
        match = lookup(maps, origin, estimate[:, None])[:, 0]
        templates = state.templates
        if p.template_update > 0:
            current = patches(frame.gray, estimate, p.template_size)
            templates = ((1 - p.template_update) * templates + p.template_update * current).astype(np.float32)
        return {"points": estimate.astype(np.float32),
                "point_confidence": np.clip(match, 0, 1).astype(np.float32),
                "state_out": ParticleState(parts, w, templates)}
