"""Shape-constrained cascaded regression: the coarse part of the search.

Each stage reads HOG descriptors (:mod:`nodeflow_capture.asm.hog`) at the current
landmarks, on one pyramid level with one cell size, and predicts by a linear
(ridge) map the correction of the shape in the model frame, expressed in the
shape model's own basis (the four similarity motions of the mean and the PCA
modes); the corrected points are then fitted by the shape model with its
parameters limited, as in every ASM step (Xiong & De la Torre 2013's
supervised descent, kept inside the point distribution model).

Training draws starting shapes around each training face, and around an
occluded copy of it, the way the detector places them (pose scatter measured
on the detected training faces) and runs the stages in sequence, each
trained on where the previous ones leave the shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from nodeflow_capture.asm.face_frame import FaceFrame
from nodeflow_capture.asm.hog import landmark_hog
from nodeflow_capture.asm.shape_model import ShapeModel, Similarity


@dataclass(frozen=True)
class Stage:
    """One regression stage.

    Attributes
    ----------
    level : int
        Pyramid level it reads.
    cell : int
        HOG cell size, px of that level.
    cells : int
        HOG cells per side.
    feature_mean : (F,) float32
    weights : (F, C) float32
        Ridge map from centred features to basis coefficients.
    target_mean : (C,) float32
    """

    level: int
    cell: int
    cells: int
    feature_mean: np.ndarray
    weights: np.ndarray
    target_mean: np.ndarray


def correction_basis(shape_model: ShapeModel) -> np.ndarray:
    """(2N, 4 + K) orthonormal basis: similarity motions of the mean shape, then the modes."""
    mean = shape_model.mean
    ones = np.ones(len(mean))
    zeros = np.zeros(len(mean))
    similarity = np.stack([np.column_stack([ones, zeros]).ravel(), np.column_stack([zeros, ones]).ravel(),
                           mean.ravel(), np.column_stack([-mean[:, 1], mean[:, 0]]).ravel()], axis=1)
    q, _ = np.linalg.qr(np.hstack([similarity, shape_model.modes]))
    return q


def features(frame: FaceFrame, points: np.ndarray, angle: float, level: int, cell: int,
             cells: int) -> np.ndarray:
    """(N·D,) descriptors of crop points (N, 2, level-0 px) on pyramid level ``level``."""
    return landmark_hog(frame.levels[level], points / 2**level, angle, cell, cells).ravel()


def apply_stage(stage: Stage, basis: np.ndarray, shape_model: ShapeModel, frame: FaceFrame,
                pose: Similarity, b: np.ndarray,
                fit_iterations: int = 2) -> tuple[Similarity, np.ndarray, np.ndarray]:
    """One stage's correction of (pose, b), followed by the constrained shape-model fit.

    Returns the new pose and parameters and the (N, D) descriptors the stage
    read (the last stage's also tell which landmarks are covered,
    :mod:`nodeflow_capture.asm.occlusion`). The fit starts from the previous
    stage's parameters ``b``, so two of its alternations suffice: on the 242
    held-out faces two and four gave the same figures (mean NME 0.0596,
    failure rate 0.073, with the model before occlusion training), one a
    median of 0.0397 instead of 0.0395.
    """
    model_shape = shape_model.shape(b)
    f = features(frame, pose.apply(model_shape), pose.angle, stage.level, stage.cell, stage.cells)
    coef = (f - stage.feature_mean) @ stage.weights + stage.target_mean
    corrected = model_shape + (basis @ coef).reshape(-1, 2)
    pose, b = shape_model.fit(pose.apply(corrected), b=b, iterations=fit_iterations)
    return pose, b, f.reshape(len(model_shape), -1)


def ridge_fit(x: np.ndarray, y: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ridge regression y ≈ (x - x̄) W + ȳ; ``ridge`` scales the mean feature variance.

    Returns x̄ (F,), W (F, C), ȳ (C,), float32.
    """
    x_mean, y_mean = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - x_mean, y - y_mean
    n, f = xc.shape
    if n >= f:
        gram = xc.T @ xc
        gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / f
        w = np.linalg.solve(gram, xc.T @ yc)
    else:
        gram = xc @ xc.T
        gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / f
        w = xc.T @ np.linalg.solve(gram, yc)
    return x_mean.astype(np.float32), w.astype(np.float32), y_mean.astype(np.float32)


def train_stage(level: int, cell: int, cells: int, samples: list, basis: np.ndarray,
                shape_model: ShapeModel, ridge: float) -> tuple[Stage, np.ndarray]:
    """Train one stage on ``samples``: (frame, truth crop points (N, 2), pose, b) per start.

    Returns the stage and the descriptors it was trained on, (S, N, D)
    float32. The caller moves the samples on with :func:`apply_stage` afterwards.
    """
    n = len(shape_model.mean)
    x = np.stack([features(fr, pose.apply(shape_model.shape(b)), pose.angle, level, cell, cells)
                  for fr, _, pose, b in samples]).astype(np.float32)
    y = np.stack([basis.T @ (pose.invert(truth) - shape_model.shape(b)).ravel()
                  for _, truth, pose, b in samples])
    stage = Stage(level, cell, cells, *ridge_fit(x.astype(np.float64), y, ridge))
    return stage, x.reshape(len(samples), n, -1)
