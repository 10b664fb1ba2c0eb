"""Point distribution model: generalised Procrustes alignment and PCA of landmark shapes.

Shapes are (N, 2) arrays of pixel coordinates. The model frame is the
Procrustes mean, centred and scaled to a root-mean-square radius of
``reference_radius`` pixels, so a pose scale of 1 means "the size the
profile models were trained at".
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from nodeflow_capture.geometry import rms_radius


@dataclass(frozen=True)
class Similarity:
    """x ↦ scale · R(angle) · x + shift, applied to (..., 2) points."""

    scale: float
    angle: float
    shift: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.angle), np.sin(self.angle)
        rot = self.scale * np.array([[c, -s], [s, c]])
        return points @ rot.T + self.shift

    def invert(self, points: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.angle), np.sin(self.angle)
        rot = np.array([[c, s], [-s, c]]) / self.scale
        return (points - self.shift) @ rot.T

    def after(self, other: Similarity) -> Similarity:
        """The similarity ``x ↦ self(other(x))``."""
        turn = complex(np.exp(1j * (self.angle + other.angle)))
        return Similarity(self.scale * other.scale, float(np.angle(turn)), self.apply(other.shift))


def align_similarity(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None) -> Similarity:
    """The similarity taking ``source`` (N, 2) closest to ``target`` (N, 2), weighted least squares."""
    if weights is None:
        cs, ct = source.mean(axis=0), target.mean(axis=0)
        s, t = source - cs, target - ct
        dot, cross, norm = float(np.sum(s * t)), float(np.sum(s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0])), \
            float(np.sum(s * s))
    else:
        w = np.asarray(weights, np.float64)
        w = w / w.sum()
        cs, ct = w @ source, w @ target
        s, t = source - cs, target - ct
        dot = float(w @ (s * t).sum(axis=1))
        cross, norm = float(w @ (s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0])), float(w @ (s * s).sum(axis=1))
    norm = max(norm, 1e-12)
    a_re, a_im = dot / norm, cross / norm
    scale, angle = float(np.hypot(a_re, a_im)), float(np.arctan2(a_im, a_re))
    rotated = np.array([a_re * cs[0] - a_im * cs[1], a_im * cs[0] + a_re * cs[1]])
    return Similarity(scale, angle, ct - rotated)


def procrustes(shapes: np.ndarray, reference_radius: float,
               iterations: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Generalised Procrustes alignment.

    Parameters
    ----------
    shapes : (S, N, 2) float
    reference_radius : float
        RMS radius the mean is scaled to, px.

    Returns
    -------
    mean : (N, 2) centred mean shape
    aligned : (S, N, 2) every shape aligned to the mean by a similarity
    """
    mean = shapes[0] - shapes[0].mean(axis=0)
    mean *= reference_radius / rms_radius(mean)
    aligned = shapes
    for _ in range(iterations):
        aligned = np.stack([align_similarity(s, mean).apply(s) for s in shapes])
        new = align_similarity(aligned.mean(axis=0), mean).apply(aligned.mean(axis=0))
        new -= new.mean(axis=0)
        new *= reference_radius / rms_radius(new)
        converged = np.abs(new - mean).max() < 1e-6 * reference_radius
        mean = new
        if converged:
            break
    return mean, aligned


@dataclass(frozen=True)
class ShapeModel:
    """x = mean + modes @ b, b limited to ±limit·sqrt(variances).

    Attributes
    ----------
    mean : (N, 2) model-frame mean shape, px at the reference scale
    modes : (2N, K) orthonormal modes (columns), x-y interleaved
    variances : (K,) variance of each mode, px²
    limit : float
        Bound on each parameter in standard deviations.
    """

    mean: np.ndarray
    modes: np.ndarray
    variances: np.ndarray
    limit: float = 3.0

    @classmethod
    def train(cls, shapes: np.ndarray, reference_radius: float, variance_kept: float,
              limit: float = 3.0) -> tuple[ShapeModel, np.ndarray]:
        """PCA of Procrustes-aligned shapes (S, N, 2) keeping ``variance_kept`` of the variance.

        Returns the model and the aligned shapes (S, N, 2).
        """
        mean, aligned = procrustes(shapes, reference_radius)
        dev = (aligned - mean).reshape(len(shapes), -1)
        _, sing, vt = np.linalg.svd(dev, full_matrices=False)
        var = sing**2 / max(len(shapes) - 1, 1)
        k = int(np.searchsorted(np.cumsum(var) / var.sum(), variance_kept) + 1)
        return cls(mean, vt[:k].T.copy(), var[:k].copy(), limit), aligned

    @property
    def n_modes(self) -> int:
        return len(self.variances)

    def shape(self, b: np.ndarray) -> np.ndarray:
        """(N, 2) model-frame shape of parameters b (K,)."""
        return self.mean + (self.modes @ b).reshape(-1, 2)

    def params(self, shape: np.ndarray) -> np.ndarray:
        """(K,) parameters of a model-frame shape (N, 2), unconstrained."""
        return self.modes.T @ (shape - self.mean).ravel()

    def constrain(self, b: np.ndarray) -> np.ndarray:
        bound = self.limit * np.sqrt(self.variances)
        return np.clip(b, -bound, bound)

    @cached_property
    def _complex(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The model as complex numbers x + iy: mean (N,), modes (N, K), their adjoint (K, N), bounds (K,)."""
        modes = self.modes[0::2] + 1j * self.modes[1::2]
        return (self.mean[:, 0] + 1j * self.mean[:, 1], modes, modes.conj().T.copy(),
                self.limit * np.sqrt(self.variances))

    def fit(self, target: np.ndarray, weights: np.ndarray | None = None, b: np.ndarray | None = None,
            iterations: int = 4) -> tuple[Similarity, np.ndarray]:
        """Pose and constrained parameters whose shape best matches image points ``target`` (N, 2).

        Alternates :func:`align_similarity` of the model's shape onto the target
        and the constrained parameters of the target brought into the model
        frame, ``iterations`` times; computed on complex numbers (a similarity is
        ``z -> a z + t``), which gives the same numbers with far fewer array calls.
        """
        mean, modes, adjoint, bound = self._complex
        t = np.asarray(target, np.float64) @ np.array([1.0, 1j])
        w = None if weights is None else np.asarray(weights, np.float64) / np.sum(weights)
        n, low = len(t), -bound
        centre_t = t.sum() / n if w is None else w @ t
        t0 = t - centre_t
        b = np.zeros(self.n_modes) if b is None else np.asarray(b, np.float64)
        for step in range(max(iterations, 1)):
            shape = mean + modes @ b
            centre_s = shape.sum() / n if w is None else w @ shape
            s0 = shape - centre_s
            if w is None:
                a = (s0.conj() @ t0) / max(float((s0.real**2 + s0.imag**2).sum()), 1e-12)
            else:
                a = (w * s0.conj()) @ t0 / max(float(w @ (s0.real**2 + s0.imag**2)), 1e-12)
            shift = centre_t - a * centre_s
            if step < iterations:
                b = np.minimum(np.maximum((adjoint @ ((t - shift) / a - mean)).real, low), bound)
        return Similarity(float(abs(a)), float(np.angle(a)), np.array([shift.real, shift.imag])), b

    def moved_pose(self, pose: Similarity, move: np.ndarray) -> Similarity:
        """``pose`` changed by a relative move (4,): log scale, angle (rad), shift in posed mean radii."""
        radius = rms_radius(self.mean) * pose.scale
        return Similarity(pose.scale * np.exp(move[0]), pose.angle + move[1], pose.shift + radius * move[2:])

    def image_shape(self, pose: Similarity, b: np.ndarray) -> np.ndarray:
        """(N, 2) image points of pose and parameters."""
        return pose.apply(self.shape(b))
