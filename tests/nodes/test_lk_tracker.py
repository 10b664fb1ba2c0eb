"""LKTracker: sub-pixel accuracy on known shifts, init pass-through, confidence."""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.lk_tracker import LKTracker
from nodeflow_capture.synthetic_face import SyntheticFace
from nodeflow_capture.types import Frame


def _shifted(bgr: np.ndarray, dx: float, dy: float) -> np.ndarray:
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(bgr, m, bgr.shape[1::-1], flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def test_known_subpixel_shift_is_recovered():
    src = SyntheticFace("s", SyntheticFace.Params(frames=1, noise=0, brightness=0))
    src.open()
    _, out = next(iter(src.packets()))
    frame0 = out["frame"]
    frame1 = Frame(1, 1 / 30, _shifted(frame0.bgr, 1.3, -0.7))
    lk = LKTracker("lk")
    lk.open()
    from nodeflow_capture.markup import load_markup

    pts = load_markup("capture44").select(out["landmarks"])
    res = lk.process(1, frame=frame1, prev_frame=frame0, prev_points=pts)
    err = np.linalg.norm(res["points"] - (pts + [1.3, -0.7]), axis=1)
    assert np.median(err) < 0.1
    assert res["confidence"].shape == (44,) and np.median(res["confidence"]) > 0.5


def test_init_passes_through_and_nothing_without_history():
    lk = LKTracker("lk")
    lk.open()
    frame = Frame(0, 0.0, np.zeros((50, 50, 3), np.uint8))
    pts = np.full((44, 2), 10.0, np.float32)
    out = lk.process(0, frame=frame, init=pts)
    np.testing.assert_array_equal(out["points"], pts)
    assert (out["confidence"] == 1).all()
    assert lk.process(1, frame=frame) is None
