"""Scores against reference landmarks: the 68-point score of a landmarks CSV."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.evaluation.reference import Reference, ReferenceFileError, score_landmarks68


def _reference(frames: int = 4) -> Reference:
    rng = np.random.default_rng(0)
    base = rng.random((frames, 68, 2)) * 50 + 100
    base[:, 36] = [100, 120]
    base[:, 45] = [150, 120]
    b = base.copy()
    b[..., 0] += 1.0
    return Reference(np.stack([base - [0.5, 0], b - [0.5, 0]]))


def test_the_68_point_score_is_the_mean_distance_by_the_outer_eye_corners():
    reference = _reference()
    points = reference.mean() + [3.0, 4.0]
    points[0, :10] = np.nan
    valid = np.array([True, True, False, True])
    score = score_landmarks68(points, valid, reference)
    np.testing.assert_allclose(score.capture[[0, 1, 3]], 5.0 / 50.0)
    assert np.isnan(score.capture[2])
    np.testing.assert_allclose(score.trackers, 1.0 / 50.0)
    assert score.summary()["valid_frames"] == 3


def test_landmarks_of_another_length_are_refused():
    with pytest.raises(ReferenceFileError, match="the reference has 4 frames"):
        score_landmarks68(np.zeros((3, 68, 2)), np.ones(3, bool), _reference())
