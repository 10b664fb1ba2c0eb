"""Face detection: a face is found and placed, a face-less image reports no face."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.asm.detect import Detection, FaceDetector
from nodeflow_capture.face_images import ASTRONAUT, shipped_image

ROCKET = Path(__file__).resolve().parents[2] / "data" / "rocket.jpg"


def test_a_face_less_image_reports_no_face():
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.integers(0, 255, (360, 640), dtype=np.uint8), (0, 0), 3)
    for detector in (FaceDetector(), FaceDetector(confirm_fallbacks=True)):
        assert detector.detect(noise) is None
        assert detector.detect(np.full((360, 640), 128, np.uint8)) is None
        assert detector.detect(cv2.imread(str(ROCKET), cv2.IMREAD_GRAYSCALE)) is None


def test_confirming_fallbacks_rejects_a_false_face_a_rotated_try_finds():
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.integers(0, 255, (360, 640), dtype=np.uint8), (0, 0), 1)
    found = FaceDetector().detect(noise)
    assert found is not None and found.angle != 0, "the unconfirmed fallbacks find a face in this noise"
    assert FaceDetector(confirm_fallbacks=True).detect(noise) is None


def test_the_astronaut_face_is_found():
    gray = cv2.cvtColor(shipped_image(ASTRONAUT), cv2.COLOR_BGR2GRAY)
    found = FaceDetector().detect(gray)
    assert found is not None and found.kind == "frontal"
    assert 150 < found.centre[0] < 300 and 50 < found.centre[1] < 250


def test_placing_and_reading_back_a_box_shape_through_rotation_and_mirror():
    rng = np.random.default_rng(1)
    shape = rng.uniform(0, 1, (68, 2))
    for angle, mirrored in ((0.0, False), (20.0, False), (0.0, True), (-40.0, True)):
        det = Detection("frontal", (100.0, 80.0, 150.0, 150.0), angle, mirrored, (640, 360))
        np.testing.assert_allclose(det.to_box(det.place(shape)), shape, atol=1e-9)
