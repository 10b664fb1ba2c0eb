"""SyntheticFace3D: exact truth of a face turning in 3D, and which of its points the camera sees."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.geometry import project
from nodeflow_capture.synthetic_face3d import SyntheticFace3D


def _clip(**params):
    src = SyntheticFace3D("s", SyntheticFace3D.Params(frames=40, **params))
    src.open()
    return src, [out for _, out in src.packets()]


def test_truth_follows_the_landmark_vertices_and_the_far_cheek_hides_at_a_turn():
    src, clip = _clip(yaw_deg=35.0, pitch_deg=0.0)
    marks0 = clip[0]["first_landmarks"].astype(np.float64)
    for t in (0, 10):  # frame 10: the yaw's peak (a quarter of the clip)
        truth = clip[t]["truth"]
        exact = project(src.rig.K1, src.scene.camera_vertices(t)[src.scene.face.landmark_vertex])
        assert np.abs(truth.map(marks0) - exact).max() < 0.05
    assert clip[0]["truth"].visible(marks0).all(), "a frontal face shows its landmarks"
    seen = clip[10]["truth"].visible(marks0)
    jaw = np.arange(17)
    assert not seen[jaw].all() and seen[36:48].all(), "turned: part of the jaw line hides, the eyes do not"


def test_the_hand_hides_what_it_covers():
    _, clip = _clip(occluder=True)
    marks0 = clip[0]["first_landmarks"].astype(np.float64)
    mouth = np.arange(48, 68)
    frames = [out for out in clip if out["covered"].any()]
    assert frames, "the hand comes into view"
    assert any(not out["truth"].visible(marks0)[mouth].all() for out in frames)
    assert all(out["covered"].dtype == bool for out in frames)


def test_low_resolution_jpeg_frames_have_the_asked_size():
    _, clip = _clip(width=176, height=144, focal=220.0, jpeg_quality=30)
    assert clip[0]["frame"].bgr.shape == (144, 176, 3)
