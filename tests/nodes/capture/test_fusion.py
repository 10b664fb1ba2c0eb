"""The running mean offset of the landmark estimate, in the face's own frame."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.fusion import offsets_at, similarity_gain, update_offsets

RNG = np.random.default_rng(0)
SHAPE = RNG.uniform(-50, 50, (44, 2))


def similar(points: np.ndarray, angle: float, scale: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return scale * points @ np.array([[c, s], [-s, c]]) + np.array(shift)


def test_the_gain_undoes_the_face_s_roll_and_scale():
    points = similar(SHAPE, 0.4, 1.7, (300.0, 200.0))
    k = similarity_gain(points, SHAPE)
    assert np.isclose(abs(k), 1 / 1.7) and np.isclose(np.angle(k), -0.4)


def test_a_lasting_offset_is_learnt_in_the_face_s_frame_and_follows_the_head():
    bias = RNG.normal(0, 3, (44, 2))  # the first frame's landmark error, in the shape's frame
    mean = np.zeros(44, complex)
    for t in range(40):
        angle, scale = 0.3 * np.sin(t / 5), 1.0 + 0.2 * np.cos(t / 7)
        points = similar(SHAPE, angle, scale, (320 + t, 240))
        truth = similar(SHAPE + bias, angle, scale, (320 + t, 240))
        estimate = truth + RNG.normal(0, 1.5, truth.shape)  # the per-frame fit: right on average, jittery
        mean = update_offsets(mean, points, estimate, SHAPE, np.ones(44), 0.2)
    fused = points + offsets_at(mean, points, SHAPE)
    assert np.abs(fused - truth).mean() < 0.35 * np.abs(points - truth).mean()
    assert np.abs(fused - truth).mean() < 0.6 * np.abs(estimate - truth).mean()  # less than one fit's noise


def test_an_untrusted_point_keeps_its_mean():
    mean = np.full(44, 2 + 1j)
    trust = np.ones(44)
    trust[:10] = 0
    moved = update_offsets(mean, SHAPE, SHAPE + 30.0, SHAPE, trust, 0.5)
    np.testing.assert_array_equal(moved[:10], mean[:10])
    assert np.all(np.abs(moved[10:] - mean[10:]) > 10)
