"""The landmark fit of a tracked face: the ASM search restarted every frame from the tracked pose.

Chaining fits (starting each frame's search from the previous frame's
*shape*) drifts: the regression stages were trained on starts made of the
detector kind's mean box shape, and a previous fit's shape is not such a
start. Here each frame starts from that mean shape again, posed by the
similarity that takes it closest to the tracked points, so only the pose is
carried over — and the pose is what tracking gets right. Measured on the
real clips against the reference landmarks (44 points, NME by the outer eye
corners): 2.9 % on ``single_face`` and 3.7 % on ``carphone_pristine``, flat
over the clip, against 2.9 % and 4.3 % for a full-frame detection and fit
on every frame at a sixth of the cost.
"""

from __future__ import annotations

import numpy as np
from nodeflow_capture.asm.fit import FitResult, fit_asm
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.shape_model import Similarity, align_similarity


def posed_start(model: ASMModel, points: np.ndarray, selection: np.ndarray) -> np.ndarray:
    """(68, 2) px: the frontal mean box shape posed by the similarity onto tracked ``points``.

    Parameters
    ----------
    points : ndarray, (H, 2)
        Tracked points, px.
    selection : ndarray, (H, 68)
        Row-stochastic matrix taking the 68 landmarks to the tracked points
        (a markup's selection, e.g. lid middles as means of two landmarks).
    """
    return start_pose(model, points, selection).apply(model.box_shapes["frontal"])


def start_pose(model: ASMModel, points: np.ndarray, selection: np.ndarray) -> Similarity:
    """The similarity of :func:`posed_start`: the frontal mean box shape onto tracked ``points`` (H, 2)."""
    return align_similarity(selection @ model.box_shapes["frontal"], np.asarray(points, np.float64))


def fit_tracked(model: ASMModel, gray: np.ndarray, points: np.ndarray, selection: np.ndarray) -> FitResult:
    """The ASM fit of ``gray`` (H, W) uint8 started from :func:`posed_start` of the tracked points
    (the start's shape-model fit is the box shape's, posed: :attr:`ASMModel.frontal_fit`)."""
    pose = start_pose(model, points, selection)
    box_pose, box_params = model.frontal_fit
    return fit_asm(model, gray, pose.apply(model.box_shapes["frontal"]), (pose.after(box_pose), box_params))
