"""SyntheticFace: exact ground truth, invertible smooth motion, real photos."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.face_motion import FaceMotion
from nodeflow_capture.synthetic_face import SyntheticFace


@pytest.fixture(scope="module")
def source():
    node = SyntheticFace("src", SyntheticFace.Params(frames=60, noise=0.0, brightness=0.0))
    node.open()
    return node


def test_first_frame_is_the_placed_photo_and_truth_is_identity(source):
    _, out = next(iter(source.packets()))
    diff = np.abs(out["frame"].bgr.astype(float) - np.clip(np.rint(source.canvas), 0, 255))
    assert diff.max() <= 1.0
    pts = np.random.default_rng(0).uniform([100, 100], [500, 400], (50, 2))
    np.testing.assert_allclose(out["truth"].map(pts), pts, atol=1e-9)


def test_render_map_is_the_exact_inverse_of_the_truth(source):
    for t in (10, 25, 40):
        map_x, map_y = source.source_map(t)
        ys, xs = np.mgrid[8:472:7, 8:632:7]
        pix = np.c_[xs.ravel(), ys.ravel()].astype(float)
        back = np.c_[map_x[ys.ravel(), xs.ravel()], map_y[ys.ravel(), xs.ravel()]]
        np.testing.assert_allclose(source.motion.forward(back, t), pix, atol=2e-3)


def test_motion_is_a_smooth_contraction_with_all_expressions_active(source):
    motion: FaceMotion = source.motion
    pts = np.random.default_rng(1).uniform([150, 80], [490, 420], (4000, 2))
    worst = 0.0
    for t in range(0, 60, 3):
        _, jac = motion.displacement(pts, t, jacobian=True)
        worst = max(worst, float(np.linalg.norm(jac, ord=2, axis=(1, 2)).max()))
    assert worst < 0.5
    seen = {k for t in range(60) for k, v in motion.profile(t).items() if v > 0.5}
    assert seen == {"mouth_open", "smile", "brow_raise", "blink"}


def test_landmarks_follow_the_truth(source):
    packets = list(source.packets())
    t, (_, out) = 30, packets[30]
    np.testing.assert_allclose(out["landmarks"], source.motion.forward(source.landmarks0, t), atol=1e-3)
    assert "first_landmarks" in packets[0][1] and "first_landmarks" not in out


def test_a_faces68_photo_works(shared_data):
    image = sorted((shared_data / "faces68" / "train" / "helen").glob("*.jpg"))[0]
    node = SyntheticFace("src", SyntheticFace.Params(image=str(image), frames=3))
    node.open()
    frames = [out["frame"] for _, out in node.packets()]
    assert frames[0].shape == (480, 640) and len(frames) == 3
