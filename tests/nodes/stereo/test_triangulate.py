"""Triangulation: exact pairs give the points back with zero reprojection error; noise and NaN are handled."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.geometry import project
from nodeflow_capture.stereo.synthetic import rig_calibration
from nodeflow_capture.stereo.triangulate import triangulate


def _pairs(n: int = 200):
    calibration = rig_calibration(640, 480, 800, 80)
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-100, 150, n), rng.uniform(-80, 80, n), rng.uniform(450, 750, n)])
    left = project(calibration.K1, points)
    right = project(calibration.K2, points @ calibration.R.T + calibration.T)
    return calibration, points, left, right


def test_exact_pairs_give_the_points_back():
    calibration, points, left, right = _pairs()
    found, error = triangulate(calibration, left, right)
    np.testing.assert_allclose(found, points, atol=1e-6)
    assert error.max() < 1e-6


def test_noisy_pairs_are_refined_and_their_error_reported():
    calibration, points, left, right = _pairs()
    rng = np.random.default_rng(1)
    noisy_left, noisy_right = left + rng.normal(0, 0.2, left.shape), right + rng.normal(0, 0.2, right.shape)
    _, linear_error = triangulate(calibration, noisy_left, noisy_right, refine=0)
    refined, refined_error = triangulate(calibration, noisy_left, noisy_right)
    assert refined_error.mean() <= linear_error.mean() + 1e-9
    assert 0.05 < refined_error.mean() < 0.3
    depth_error = np.abs(refined[:, 2] - points[:, 2])
    assert np.median(depth_error) < 2.0


def test_a_missing_vertex_gives_nan_not_a_guess():
    calibration, _, left, right = _pairs(5)
    left[2] = np.nan
    found, error = triangulate(calibration, left, right)
    assert np.isnan(found[2]).all() and np.isnan(error[2]) and np.isfinite(found[[0, 1, 3, 4]]).all()
