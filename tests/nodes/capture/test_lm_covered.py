"""The mesh tracker's stiffer smoothness under a covered patch: weights from the previous frame's
visibility, and a hand's pixels that move like the face drag the covered vertices less."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.capture.lm import LMParams, covered_weights
from nodeflow_capture.lm_mesh_tracker import LMMeshTracker
from nodeflow_capture.types import Frame

MOTION = np.float32([[1.0, -0.02, 3.0], [0.02, 1.0, -2.0]])


def test_covered_weights_rise_from_one_at_the_threshold_to_one_plus_the_stiffness_at_zero():
    params = LMParams(covered_stiffness=6.0, covered_below=0.25)
    w = covered_weights(np.array([1.0, 0.5, 0.25, 0.125, 0.0]), params)
    assert w == pytest.approx([1.0, 1.0, 1.0, 4.0, 7.0])
    assert (covered_weights(np.array([0.0, 0.3]), LMParams(covered_stiffness=0)) == 1).all()


def _dragged_patch(scene, params: LMParams, visibility: float = 0.05, drag: float = 8.0):
    """Tracked vertices and truth (V, 2) on a frame moved by ``MOTION`` whose disc over the mouth
    shows the face moved ``drag`` px further down (a hand that looks like skin), and the disc's
    vertices, marked covered with ``visibility`` on the previous frame."""
    frame, mesh = scene
    size = frame.bgr.shape[1::-1]
    img = cv2.warpAffine(frame.bgr, MOTION, size, flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    truth = mesh.vertices @ MOTION[:, :2].T + MOTION[:, 2]
    centre = mesh.vertices.mean(axis=0) + [0.0, 35.0] + MOTION[:, 2]
    further = MOTION + np.float32([[0, 0, 0], [0, 0, drag]])
    dragged = cv2.warpAffine(frame.bgr, further, size, flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    gy, gx = np.mgrid[0:frame.shape[0], 0:frame.shape[1]]
    disc = (gx - centre[0]) ** 2 + (gy - centre[1]) ** 2 < 28.0**2
    img[disc] = dragged[disc]
    covered = np.linalg.norm(truth - centre, axis=1) < 28.0
    lm = LMMeshTracker("lm", params)
    lm.open()
    v0 = lm.process(0, frame=frame, mesh=mesh)["vertices"]
    out = lm.process(1, frame=Frame(1, 1 / 30, img), mesh=mesh, guess=v0, prev_frame=frame, prev_vertices=v0,
                     prev_visibility=np.where(covered, visibility, 1.0).astype(np.float32))
    return out["vertices"], truth, covered


def test_skin_like_pixels_under_the_hand_drag_a_stiffened_patch_less(scene):
    stiff, truth, covered = _dragged_patch(scene, LMParams(iterations=20))
    soft, _, _ = _dragged_patch(scene, LMParams(iterations=20, covered_stiffness=0))
    error = {name: np.linalg.norm(v - truth, axis=1) for name, v in (("stiff", stiff), ("soft", soft))}
    assert covered.sum() >= 10
    # measured 3.1 against 5.7 px; the visible vertices one edge away 1.4 either way (this hand moves
    # like skin: a stiff patch follows it as a whole, so on such a hand the neighbours gain nothing)
    assert error["stiff"][covered].mean() < 0.7 * error["soft"][covered].mean()
    assert error["stiff"][~covered].mean() < 0.5, "the visible face is tracked"


def test_a_frame_without_covered_vertices_is_tracked_as_without_the_stiffness(scene):
    seen, _, _ = _dragged_patch(scene, LMParams(iterations=3), visibility=0.3)  # above covered_below
    plain, _, _ = _dragged_patch(scene, LMParams(iterations=3, covered_stiffness=0), visibility=0.3)
    assert (seen == plain).all()
