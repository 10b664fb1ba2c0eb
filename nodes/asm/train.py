"""Training the ASM from annotated faces (``nodeflow asm train``).

Procrustes + PCA shape model of the training shapes and their mirror images;
per level and landmark, the mean and covariance of the normalised derivative
profiles (1D), and at the finest level of gradient patches (2D), at the true points; per detector
kind, the median true shape in the detection box; the pose scatter of those
starting shapes around the truth, from which the regression stages draw
their training starts. Each training shape is also shown with a random
occluder in front of it (:mod:`nodeflow_capture.asm.occlusion`), from which
the stages learn to place covered landmarks and a classifier learns which
landmarks are covered. The validation faces are left out and named in the file.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.asm.dataset import detection_matches, find_faces, mirror_face, split
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.face_frame import FaceFrame, face_frame
from nodeflow_capture.asm.fit import start_shape
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.asm.model_file import ASMModel, SearchSettings
from nodeflow_capture.asm.occlusion import (
    covered_labels,
    occlude,
    occluder_mask,
    occluder_texture,
    train_covered_classifier,
)
from nodeflow_capture.asm.patches import gradient_patches, sample_grids, train_patch_model
from nodeflow_capture.asm.profiles import profiles_at, train_profile_model
from nodeflow_capture.asm.regression import apply_stage, correction_basis, train_stage
from nodeflow_capture.asm.shape_model import ShapeModel, align_similarity
from nodeflow_capture.errors import InputError
from tqdm import tqdm


def pose_vector(shape_model: ShapeModel, points: np.ndarray) -> np.ndarray:
    """(4,) log scale, angle, shift x and y (in reference radii) of the mean aligned to ``points``."""
    pose = align_similarity(shape_model.mean, points)
    return np.array([np.log(pose.scale), pose.angle, *pose.shift])


def pose_scatter(shape_model: ShapeModel, pairs: list) -> tuple[np.ndarray, np.ndarray]:
    """Mean (4,) and covariance (4, 4) of start poses relative to true poses, in the truth's frame.

    ``pairs`` holds (start (N, 2), truth (N, 2)) image points.
    """
    radius = np.sqrt(np.mean(np.sum(shape_model.mean**2, axis=1)))
    rel = []
    for start, truth in pairs:
        ps, pt = pose_vector(shape_model, start), pose_vector(shape_model, truth)
        scale = np.exp(pt[0]) * radius
        rel.append([ps[0] - pt[0], ps[1] - pt[1], (ps[2] - pt[2]) / scale, (ps[3] - pt[3]) / scale])
    rel = np.asarray(rel)
    return rel.mean(axis=0), np.cov(rel.T)


def occluded_frame(frame: FaceFrame, crop_points: np.ndarray, sources: list[np.ndarray],
                   rng: np.random.Generator) -> tuple[FaceFrame, np.ndarray]:
    """The face crop with a random occluder in front of it, and which of its landmarks it covers (N,) bool."""
    crop = frame.levels[0]
    alpha = occluder_mask(rng, crop.shape[0], crop_points)
    levels = [occlude(crop, alpha, occluder_texture(rng, crop.shape[0], sources))]
    for _ in range(len(frame.levels) - 1):
        levels.append(cv2.pyrDown(levels[-1]))
    return FaceFrame(levels, frame.affine), covered_labels(alpha, crop_points)


def train_asm(data: Path, settings: SearchSettings | None = None, variance_kept: float = 0.98,
              limit: float = 3.0, ridge: float = 0.05, max_faces: int | None = None,
              progress: bool = True, seed: int = 0) -> ASMModel:
    """Train a model on the training split of the faces under ``data``.

    Parameters
    ----------
    data : Path
        Folder searched recursively for images with ``.pts`` files.
    settings : SearchSettings
    variance_kept : float
        Share of the shape variance the kept modes explain.
    limit : float
        Shape parameter bound, standard deviations.
    ridge : float
        Covariance regularisation, share of the mean profile variance.
    max_faces : int, optional
        Use only the first this many training faces (quick experiments).
    seed : int
        Seed of the regression stages' random starts.
    """
    settings = settings or SearchSettings()
    t0 = time.perf_counter()
    layout = ibug68()
    train, validation = split(find_faces(data))
    if max_faces:
        train = train[:max_faces]
    detector = FaceDetector()
    detections, frames, truths, profiles, patches = [], [], [], [], []
    for face in tqdm(train, desc="training faces", disable=not progress, unit="face"):
        gray, points = face.load()
        detection = detector.detect(gray)
        if detection is not None and detection_matches(detection, points):
            detections.append((detection, points))
        for image, pts in ((gray, points), mirror_face(gray, points, layout.mirror)):
            frame = face_frame(image, pts, settings.reference_radius, settings.side_radii, settings.levels)
            crop_pts = frame.to_crop(pts)
            frames.append(frame)
            truths.append((pts, crop_pts))
            profiles.append([profiles_at(frame.levels[lv], crop_pts / 2**lv, layout.normals(crop_pts),
                                         settings.half) for lv in range(settings.levels)])
    kinds = {}
    for detection, points in detections:
        kinds.setdefault(detection.kind, []).append(detection.to_box(points))
    if "frontal" not in kinds:
        raise InputError(f"{data}: the frontal face detector found none of the {len(train)} training faces")
    box_shapes = {k: np.median(np.asarray(v), axis=0) for k, v in kinds.items() if len(v) >= 5}
    shape_model, _ = ShapeModel.train(np.asarray([pts for pts, _ in truths]), settings.reference_radius,
                                      variance_kept, limit)
    for frame, (_, crop_pts) in zip(frames, truths, strict=True):
        angle = align_similarity(shape_model.mean, crop_pts).angle
        grids = sample_grids(frame.levels[0], crop_pts, angle, settings.patch_half + 1)
        patches.append(gradient_patches(grids, settings.patch_half)[:, 0, 0])
    profiles = np.asarray(profiles)
    stats = [train_profile_model(profiles[:, lv], ridge) for lv in range(settings.levels)]
    patch_model = train_patch_model(np.asarray(patches), settings.patch_components, ridge)
    partial = ASMModel(shape_model, np.stack([m for m, _ in stats]), np.stack([c for _, c in stats]),
                       patch_model, box_shapes, settings, {})
    pairs = [(start_shape(partial, d), pts) for d, pts in detections]
    scatter_mean, scatter_cov = pose_scatter(shape_model, pairs)
    basis = correction_basis(shape_model)
    rng = np.random.default_rng(seed)
    sources = [frame.levels[0] for frame in frames]
    samples, covered = [], []
    for frame, (_, crop_pts) in zip(frames, truths, strict=True):
        shown = [(frame, np.zeros(len(crop_pts), bool), settings.starts_per_face)]
        if settings.occluded_starts:
            hidden, labels = occluded_frame(frame, crop_pts, sources, rng)
            shown.append((hidden, labels, settings.occluded_starts))
        for face, labels, count in shown:
            for delta in rng.multivariate_normal(scatter_mean, scatter_cov * settings.start_spread, count):
                pose = shape_model.moved_pose(align_similarity(shape_model.mean, crop_pts), delta)
                samples.append((face, crop_pts, pose, np.zeros(shape_model.n_modes)))
                covered.append(labels)
    stages = []
    for level, cell in tqdm(settings.stages, desc="regression stages", disable=not progress, unit="stage"):
        stage, seen = train_stage(level, cell, settings.hog_cells, samples, basis, shape_model,
                                  settings.regression_ridge)
        stages.append(stage)
        samples = [(fr, t, *apply_stage(stage, basis, shape_model, fr, pose, b)[:2])
                   for fr, t, pose, b in samples]
    classifier = (train_covered_classifier(seen, np.asarray(covered))
                  if settings.occluded_starts and stages else None)
    meta = {"data": str(data), "training_faces": len(train), "training_shapes": len(truths),
            "validation_faces": [f.name for f in validation], "variance_kept": variance_kept,
            "modes": shape_model.n_modes, "ridge": ridge,
            "box_shape_faces": {k: len(v) for k, v in kinds.items()},
            "start_pose_scatter": {"mean": scatter_mean.tolist(), "cov": scatter_cov.tolist()},
            "occluded_landmark_share": float(np.mean(covered)),
            "seed": seed, "seconds": round(time.perf_counter() - t0, 1)}
    return ASMModel(shape_model, partial.profile_mean, partial.profile_inv_cov, patch_model, box_shapes,
                    settings, meta, stages, basis, classifier)
