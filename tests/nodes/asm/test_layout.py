"""The iBUG 68 layout: mirror map and contour normals."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.asm.layout import ibug68


def test_mirror_is_an_involution_that_swaps_left_and_right():
    layout = ibug68()
    assert layout.size == 68
    assert layout.mirror[36] == 45 and layout.mirror[48] == 54 and layout.mirror[8] == 8
    np.testing.assert_array_equal(layout.mirror[layout.mirror], np.arange(68))


def test_normals_are_unit_and_perpendicular_to_the_contour():
    layout = ibug68()
    theta = np.linspace(0, np.pi, 68)
    shape = np.column_stack([np.cos(theta), np.sin(theta)]) * 50
    normals = layout.normals(shape)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    tangent = shape[layout.next] - shape[layout.prev]
    assert np.abs(np.sum(normals * tangent, axis=1)).max() < 1e-9
