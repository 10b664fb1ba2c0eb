"""Similarity fitting: an exact similarity is recovered in 2D and 3D, never as a reflection."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.retarget.similarity import about, apply, fit_similarity, lift_planar
from scipy.spatial.transform import Rotation


def _similarity(d: int, rng: np.random.Generator) -> np.ndarray:
    m = np.eye(d + 1)
    rotation = Rotation.random(random_state=rng).as_matrix() if d == 3 else \
        np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    m[:d, :d] = 1.2 * rotation
    m[:d, d] = rng.normal(0, 10, d)
    return m


@pytest.mark.parametrize("d", [2, 3])
def test_an_exact_similarity_is_recovered(d):
    rng = np.random.default_rng(d)
    truth = _similarity(d, rng)
    pts = rng.uniform(-50, 50, (15, d))
    np.testing.assert_allclose(fit_similarity(pts, apply(truth, pts)), truth, atol=1e-10)


def test_a_mirror_image_is_fitted_by_a_rotation_not_a_reflection():
    pts = np.random.default_rng(0).uniform(-1, 1, (10, 2))
    m = fit_similarity(pts, pts * [-1.0, 1.0])
    assert np.linalg.det(m[:2, :2]) > 0


def test_about_moves_the_motion_to_a_new_centre_with_scaled_translation():
    m = _similarity(2, np.random.default_rng(1))
    centre, new_centre = np.array([10.0, 20.0]), np.array([100.0, 50.0])
    moved = about(m, centre, new_centre, 2.0)
    np.testing.assert_allclose(moved[:2, :2], m[:2, :2])
    np.testing.assert_allclose(apply(moved, new_centre[None])[0] - new_centre,
                               2.0 * (apply(m, centre[None])[0] - centre))


def test_lift_planar_rotates_about_z_and_scales_z_alike():
    m = _similarity(2, np.random.default_rng(2))
    lifted = lift_planar(m)
    p = np.array([[3.0, 4.0, 5.0]])
    out = apply(lifted, p)
    np.testing.assert_allclose(out[0, :2], apply(m, p[:, :2])[0])
    assert out[0, 2] == pytest.approx(1.2 * 5.0)
