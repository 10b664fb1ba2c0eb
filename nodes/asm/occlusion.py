"""Occluded training faces and the per-landmark "covered" classifier.

A landmark search trained on clean faces knows nothing of hands, hair or a
microphone: over a covered mouth it still reports a mouth, placed wherever
the occluder's edges suggest, and its patch score does not single those
points out (an edge of a hand looks much like the edge of a lip). Training
therefore also sees faces with something in front of them, as in Burgos-Artizzu
et al. 2013 (robust cascaded pose regression): a random blob — an ellipse, a
rectangle or a palm with fingers, at a random place over the face — filled
either with a piece of another training photograph (hair, clothes, another
face, background) or with smooth shaded skin, edges softened. The regression
stages learn the true shape from what stays visible; a classifier on the
descriptors the last stage reads learns which points are covered, so a fit
can say which of its points not to trust.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from nodeflow_capture.asm.regression import ridge_fit
from nodeflow_capture.geometry import rms_radius


def occluder_mask(rng: np.random.Generator, side: int, points: np.ndarray) -> np.ndarray:
    """(side, side) float32 alpha 0..1 of a random occluder over the face of crop ``points`` (N, 2).

    Its size is 0.4–1.5 face radii (RMS radius of the points) per half-axis; its
    centre is a random landmark moved by up to half a radius, so any part of
    the face may be covered, from a corner to half of it.
    """
    radius = rms_radius(points)
    at = points[rng.integers(len(points))] + rng.uniform(-0.5, 0.5, 2) * radius
    axes = rng.uniform(0.4, 1.5, 2) * radius
    angle = float(rng.uniform(0, 180))
    mask = np.zeros((side, side), np.uint8)
    kind = rng.integers(3)
    cx, cy = (round(float(v)) for v in at)
    if kind == 0:
        cv2.ellipse(mask, (cx, cy), (int(axes[0]), int(axes[1])), angle, 0, 360, 255, -1, cv2.LINE_AA)
    elif kind == 1:
        box = cv2.boxPoints(((float(at[0]), float(at[1])), (2 * float(axes[0]), 2 * float(axes[1])), angle))
        cv2.fillConvexPoly(mask, np.round(box).astype(np.int32), 255, cv2.LINE_AA)
    else:
        palm = int(0.7 * axes.mean())
        cv2.ellipse(mask, (cx, cy), (palm, int(0.9 * palm)), angle, 0, 360, 255, -1, cv2.LINE_AA)
        direction = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
        across = np.array([-direction[1], direction[0]])
        for k in range(4):
            base = at + across * (k - 1.5) * 0.45 * palm
            tip = base + direction * rng.uniform(1.3, 2.0) * palm
            cv2.line(mask, tuple(int(v) for v in base), tuple(int(v) for v in tip), 255,
                     max(int(0.35 * palm), 2), cv2.LINE_AA)
    return cv2.GaussianBlur(mask, (0, 0), 1.0).astype(np.float32) / 255


def occluder_texture(rng: np.random.Generator, side: int, sources: list[np.ndarray]) -> np.ndarray:
    """(side, side) float32: a piece of a random image of ``sources`` (each at least side x side,
    float32 gray), or smooth shaded skin (a random level, a gradient, low-frequency noise)."""
    if rng.random() < 0.5:
        image = sources[rng.integers(len(sources))]
        scale = rng.uniform(0.7, 1.4)
        rot = cv2.getRotationMatrix2D((image.shape[1] / 2, image.shape[0] / 2), float(rng.uniform(-180, 180)),
                                      scale)
        rot[:, 2] += rng.uniform(-0.3, 0.3, 2) * side
        piece = cv2.warpAffine(image, rot, (side, side), borderMode=cv2.BORDER_REFLECT)
        return piece * np.float32(rng.uniform(0.6, 1.3)) + np.float32(rng.uniform(-30, 30))
    level = rng.uniform(60, 220)
    ramp = np.linspace(-1, 1, side, dtype=np.float32)
    g = rng.normal(0, 1, 2)
    shade = (g[0] * ramp[None, :] + g[1] * ramp[:, None]) * np.float32(rng.uniform(5, 30))
    noise = cv2.GaussianBlur(rng.normal(0, 1, (side, side)).astype(np.float32), (0, 0), rng.uniform(1.5, 4))
    noise *= np.float32(rng.uniform(3, 15)) / max(float(noise.std()), 1e-6)
    return (np.float32(level) + shade + noise).astype(np.float32)


def occlude(image: np.ndarray, alpha: np.ndarray, texture: np.ndarray) -> np.ndarray:
    """(H, W) float32: ``texture`` blended over ``image`` by ``alpha`` (all (H, W)), clipped to 0..255."""
    return np.clip(image * (1 - alpha) + texture * alpha, 0, 255).astype(np.float32)


def covered_labels(alpha: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) bool: whether each point (N, 2, px of ``alpha``) lies under the occluder (alpha > 0.5)."""
    ij = np.clip(np.round(points).astype(int), 0, np.array(alpha.shape[::-1]) - 1)
    return alpha[ij[:, 1], ij[:, 0]] > 0.5


def _sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic function of ``z`` (any shape), its argument clipped to ±30 (no overflow)."""
    return 1 / (1 + np.exp(-np.clip(z, -30, 30)))


@dataclass(frozen=True)
class CoveredClassifier:
    """Which landmarks are covered, from the descriptors of all of them at once.

    A ridge regression of the covered labels on the last regression stage's
    descriptors of every landmark (an occluder is one region: whether the
    chin is covered shows in the mouth's descriptors too), its output for each
    landmark turned into a probability by a logistic calibration of its own.
    On the training faces' held-out fifth this found 53 % of the covered
    landmarks at 2.8 % false alarms (threshold 0.5), against 32 % at 8.2 % for
    a logistic regression of each landmark on its own descriptor.

    Attributes
    ----------
    feature_mean : (N·D,) float32
    weights : (N·D, N) float32
    target_mean : (N,) float32
    scale, bias : (N,) float32
        Logistic calibration of each landmark's ridge output.
    """

    feature_mean: np.ndarray
    weights: np.ndarray
    target_mean: np.ndarray
    scale: np.ndarray
    bias: np.ndarray

    def probability(self, features: np.ndarray) -> np.ndarray:
        """(N,) float64: each landmark's probability of being covered, from the descriptors (N, D)."""
        z = (features.ravel() - self.feature_mean) @ self.weights + self.target_mean
        return _sigmoid(self.scale * z + self.bias)


def train_covered_classifier(features: np.ndarray, covered: np.ndarray,
                             ridge: float = 0.3) -> CoveredClassifier:
    """Fit a :class:`CoveredClassifier` to descriptors (S, N, D) and covered labels (S, N) bool.

    ``ridge`` scales the mean feature variance (as in the regression stages).
    """
    s = len(features)
    x_mean, w, y_mean = ridge_fit(features.reshape(s, -1).astype(np.float64), covered.astype(np.float64),
                                  ridge)
    z = np.empty(covered.shape, np.float64)
    for start in range(0, s, 4096):
        z[start:start + 4096] = (features[start:start + 4096].reshape(-1, len(x_mean)) - x_mean) @ w + y_mean
    scale, bias = logistic_calibration(z, covered)
    return CoveredClassifier(x_mean, w, y_mean, scale, bias)


def logistic_calibration(z: np.ndarray, labels: np.ndarray,
                         iterations: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """Per column, the (scale, bias) of ``P(label) = σ(scale·z + bias)``, by Newton's method.

    Parameters
    ----------
    z : ndarray, (S, N)
        Scores of N columns in S samples.
    labels : ndarray, (S, N) bool

    Returns
    -------
    scale, bias : (N,) float32
    """
    y = labels.astype(np.float64)
    prior = y.mean(axis=0).clip(1e-4, 1 - 1e-4)
    theta = np.stack([np.ones(z.shape[1]), np.log(prior / (1 - prior))], axis=1)
    for _ in range(iterations):
        p = _sigmoid(theta[:, 0] * z + theta[:, 1])
        r, q = p - y, p * (1 - p)
        grad = np.stack([(r * z).sum(axis=0), r.sum(axis=0)], axis=1)
        h = np.empty((z.shape[1], 2, 2))
        h[:, 0, 0], h[:, 0, 1], h[:, 1, 1] = (q * z * z).sum(axis=0), (q * z).sum(axis=0), q.sum(axis=0)
        h[:, 1, 0] = h[:, 0, 1]
        theta -= np.linalg.solve(h + 1e-9 * np.eye(2), grad[..., None])[..., 0]
    return theta[:, 0].astype(np.float32), theta[:, 1].astype(np.float32)
