"""Points carried by a mesh: exact under affine motion inside, extrapolated near it, dropped far from it."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.landmark_map import carry, map_points

SQUARE = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], np.float64)
TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def test_points_follow_an_affine_motion_of_the_mesh_exactly():
    points = np.array([[2.0, 1.0], [7.5, 8.0], [5.0, 5.0], [11.0, 4.0]])
    landmark_map = map_points(SQUARE, TRIANGLES, points)
    assert landmark_map.carried.all()
    a = np.array([[1.2, -0.3], [0.4, 0.9]])
    moved = carry(landmark_map, SQUARE @ a.T + [30, 40], TRIANGLES)
    np.testing.assert_allclose(moved, points @ a.T + [30, 40], atol=1e-9)


def test_points_far_from_the_mesh_or_not_finite_are_not_carried():
    points = np.array([[5.0, 5.0], [40.0, 5.0], [np.nan, 1.0]])
    landmark_map = map_points(SQUARE, TRIANGLES, points, reach=0.3)
    assert landmark_map.carried.tolist() == [True, False, False]
    moved = carry(landmark_map, SQUARE + 1, TRIANGLES)
    np.testing.assert_allclose(moved[0], [6, 6])
    assert np.isnan(moved[1:]).all()
