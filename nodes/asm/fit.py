"""Multi-resolution ASM search (Cootes et al. 1995, §4–5).

From a starting shape, coarse to fine: at each pyramid level, every
landmark looks along its contour normal for the offset whose profile is
closest (Mahalanobis) to its model, sub-pixel by a parabola through the
costs; the shape model is fitted to the suggested points with its parameters
held within ±limit standard deviations; a level ends when most landmarks
stop moving or after a set number of iterations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from nodeflow_capture.asm.detect import Detection
from nodeflow_capture.asm.face_frame import FaceFrame, face_frame
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.patches import gradient_patches, patch_costs, sample_grids, search_patches
from nodeflow_capture.asm.profiles import search_offsets, subpixel_argmin
from nodeflow_capture.asm.regression import apply_stage
from nodeflow_capture.asm.shape_model import Similarity


@dataclass(frozen=True)
class FitResult:
    """An ASM fit.

    Attributes
    ----------
    points : (N, 2) float64, image px
    params : (K,) shape parameters
    score : float
        Mean Mahalanobis distance of the final profiles per profile value
        (about 1 for a typical training face; large when no face is there).
    point_scores : (N,) float64
        The same per landmark: high where a landmark's patch does not look
        like its model (a hand or hair over it, the landmark off its feature).
    iterations : int
        Search iterations over all levels.
    ms : float
        Time taken, milliseconds.
    covered : (N,) float64, optional
        Each landmark's probability of being covered (a hand, hair in front
        of it), from the covered classifier on the last regression stage's
        descriptors; None for a model without one or a search without stages.
    """

    points: np.ndarray
    params: np.ndarray
    score: float
    iterations: int
    ms: float
    point_scores: np.ndarray | None = None
    covered: np.ndarray | None = None


def fit_asm(model: ASMModel, gray: np.ndarray, start: np.ndarray,
            start_fit: tuple[Similarity, np.ndarray] | None = None) -> FitResult:
    """Fit the model to ``gray`` (H, W) from a starting shape ``start`` (N, 2) image px.

    ``settings.search`` picks the search: ``regression`` (the regression
    stages, each followed by the constrained shape-model fit), ``profiles``
    (the classical multi-resolution profile search), or ``regression+profiles``
    (the first refined by the second at level 0). ``start_fit``: the shape
    model's fit (image-frame pose, parameters) of ``start`` when known (a
    posed box shape's is the box shape's fit, posed alike); else it is fitted.
    """
    t0 = time.perf_counter()
    s, shape_model = model.settings, model.shape_model
    frame = face_frame(gray, start, s.reference_radius, s.side_radii, s.levels)
    if start_fit is None:
        pose, b = shape_model.fit(frame.to_crop(start))
    else:
        pose, b = frame.pose_to_crop(start_fit[0]), np.array(start_fit[1], np.float64)  # its own copy
    iterations, covered = 0, None
    if s.search in ("regression", "regression+profiles"):
        pose, b, iterations, last = _regression_search(model, frame, pose, b)
        if model.covered is not None and last is not None:
            covered = model.covered.probability(last)
    if s.search != "regression":
        levels = range(s.levels - 1, -1, -1) if s.search == "profiles" else [0]
        pose, b, more = _profile_search(model, frame, pose, b, levels)
        iterations += more
    x = shape_model.image_shape(pose, b)
    scores = point_scores(model, frame.levels[0], x, pose.angle)
    return FitResult(frame.to_image(x), b, float(scores.mean()), iterations,
                     1000 * (time.perf_counter() - t0), scores, covered)


def _regression_search(model: ASMModel, frame: FaceFrame, pose: Similarity,
                       b: np.ndarray) -> tuple[Similarity, np.ndarray, int, np.ndarray | None]:
    """(pose, b, stages run, the last stage's descriptors (N, D) or None)."""
    seen = None
    for stage in model.stages:
        pose, b, seen = apply_stage(stage, model.basis, model.shape_model, frame, pose, b)
    return pose, b, len(model.stages), seen


def _profile_search(model: ASMModel, frame: FaceFrame, pose: Similarity, b: np.ndarray,
                    levels: list | range) -> tuple[Similarity, np.ndarray, int]:
    s, shape_model, layout = model.settings, model.shape_model, ibug68()
    iterations = 0
    for level in levels:
        image, unit = frame.levels[level], 2.0**level
        for _ in range(s.iterations):
            x = shape_model.image_shape(pose, b) / unit
            if s.profile == "2d" and level == 0:
                moves, _ = search_patches(image, x, pose.angle, model.patch_model, s.patch_half,
                                          s.patch_reach)
            else:
                normals = layout.normals(x)
                _, costs = search_offsets(image, x, normals, model.profile_mean[level],
                                          model.profile_inv_cov[level], s.reach)
                moves = (subpixel_argmin(costs) - s.reach)[:, None] * normals
            pose, b = shape_model.fit((x + moves) * unit, b=b)
            iterations += 1
            if np.mean(np.linalg.norm(moves, axis=1) <= 1.0) >= s.converged:
                break
    return pose, b, iterations


def best_fit(model: ASMModel, gray: np.ndarray, candidates: list[Detection], params: np.ndarray | None = None,
             min_share: float = 0.5) -> tuple[Detection, FitResult, float]:
    """The fit of the best face box: (its detection, its fit, ms spent fitting every box tried).

    One box (the upright frontal face) is simply fitted. When only the
    fallbacks found the face they often disagree — a small false face in the
    rotated image, the profile cascade on a turned one — so every box at
    least ``min_share`` of the widest is fitted and the fit with the lowest
    score (patch Mahalanobis distance) is kept: boxes much smaller than the
    widest were nearly always false (a mouth, an ear).
    """
    widest = max(d.width for d in candidates)
    tried = [d for d in candidates if d.width >= min_share * widest]
    fits = [(d, fit_asm(model, gray, start_shape(model, d, params))) for d in tried]
    detection, fit = min(fits, key=lambda df: df[1].score)
    return detection, fit, float(sum(f.ms for _, f in fits))


def point_scores(model: ASMModel, image: np.ndarray, points: np.ndarray, angle: float) -> np.ndarray:
    """(N,) Mahalanobis distance per value of the level-0 patches at ``points`` (N, 2, crop px)."""
    half = model.settings.patch_half
    desc = gradient_patches(sample_grids(image, points, angle, half + 1), half)
    return patch_costs(desc, model.patch_model).reshape(len(points)).astype(np.float64) / desc.shape[-1]


def start_shape(model: ASMModel, detection: Detection, params: np.ndarray | None = None) -> np.ndarray:
    """(N, 2) image px: the detector kind's mean box shape placed in the detection.

    With ``params`` (a previous fit's shape parameters) the starting shape is
    that shape, posed like the box shape.
    """
    box = model.box_shapes.get(detection.kind, model.box_shapes["frontal"])
    placed = detection.place(box)
    if params is None:
        return placed
    pose, _ = model.shape_model.fit(placed, iterations=1)
    return model.shape_model.image_shape(pose, model.shape_model.constrain(params))
