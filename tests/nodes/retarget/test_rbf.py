"""The multiquadric RBF: exact at its centres, widths of eq. 11, affine reproduction, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget.rbf import MultiquadricRBF, centre_widths, displacement_scale, mean_edge_length


@pytest.mark.parametrize("affine", [True, False])
@pytest.mark.parametrize("dim", [2, 3])
def test_reproduces_its_centres_to_1e9_relative(affine, dim):
    rng = np.random.default_rng(dim)
    centres = rng.uniform(0, 300, (44, dim))
    values = centres * 1.3 + rng.normal(0, 5, centres.shape) + 20
    rbf = MultiquadricRBF.fit(centres, values, affine)
    error = np.abs(rbf(centres) - values).max() / np.abs(values).max()
    assert error < 1e-9


def test_widths_are_the_nearest_other_centre_distance():
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [10.0, 10.0]])
    np.testing.assert_allclose(centre_widths(centres), [3.0, 3.0, 4.0, np.hypot(7, 6)])


def test_with_the_affine_term_an_affine_map_is_reproduced_everywhere():
    rng = np.random.default_rng(0)
    centres = rng.uniform(0, 100, (30, 2))
    a, c = np.array([[1.2, 0.3], [-0.2, 0.9]]), np.array([5.0, -7.0])
    rbf = MultiquadricRBF.fit(centres, centres @ a + c, affine=True)
    elsewhere = rng.uniform(-50, 150, (200, 2))
    np.testing.assert_allclose(rbf(elsewhere), elsewhere @ a + c, atol=1e-6)
    plain = MultiquadricRBF.fit(centres, centres @ a + c, affine=False)
    assert np.abs(plain(elsewhere) - (elsewhere @ a + c)).max() > 1e-3, "only the centres are exact"


def test_bad_inputs_are_clear_errors():
    with pytest.raises(InputError, match="coincide"):
        MultiquadricRBF.fit(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]), np.zeros((3, 2)))
    with pytest.raises(InputError, match="NaN"):
        MultiquadricRBF.fit(np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 1.0]]), np.zeros((3, 2)))
    with pytest.raises(InputError, match="3 centres but 2 values"):
        MultiquadricRBF.fit(np.zeros((3, 2)) + np.arange(3)[:, None], np.zeros((2, 2)))
    with pytest.raises(InputError, match="at least 3 centres"):
        MultiquadricRBF.fit(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros((2, 2)))


def test_displacement_scale_is_the_ratio_of_mean_edge_lengths():
    tri = np.array([[0, 1, 2], [1, 3, 2]])
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    assert mean_edge_length(square, tri) == pytest.approx((4 + np.sqrt(2)) / 5)
    assert displacement_scale(square, tri, square * 2.5, tri) == pytest.approx(2.5)


@pytest.mark.parametrize("affine", [True, False])
def test_jacobian_matches_finite_differences(affine):
    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 100, (20, 2))
    rbf = MultiquadricRBF.fit(centres, np.column_stack([np.sin(centres[:, 0] / 20), centres[:, 1] ** 1.1]),
                              affine)
    x = rng.uniform(10, 90, (5, 2))
    step = 1e-5
    numeric = np.stack([(rbf(x + step * e) - rbf(x - step * e)) / (2 * step) for e in np.eye(2)], axis=2)
    np.testing.assert_allclose(rbf.jacobian(x), numeric, rtol=1e-6, atol=1e-8)
