"""Piecewise-affine warp: identity at rest, exact on affine motion, the outside untouched, clear errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget.warp2d import PiecewiseAffineWarp
from scipy.spatial import Delaunay


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(0)
    image = cv2.GaussianBlur((rng.random((512, 512, 3)) * 255).astype(np.uint8), (0, 0), 3)
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    outline = np.column_stack([256 + 150 * np.cos(t), 256 + 170 * np.sin(t)])
    inner = rng.uniform(180, 330, (150, 2))
    points = np.vstack([outline, inner])
    return image, points, Delaunay(points).simplices


def _inside(outline, shrink=5):
    mask = cv2.fillPoly(np.zeros((512, 512), np.uint8), [np.round(outline).astype(np.int32)], 1)
    return cv2.erode(mask, np.ones((shrink, shrink), np.uint8)).astype(bool)


def test_zero_displacement_returns_the_image(scene):
    image, points, triangles = scene
    out = PiecewiseAffineWarp(image, points, triangles).render(points)
    assert np.abs(out.astype(int) - image).max() <= 1


def test_an_affine_motion_of_the_mesh_is_the_affine_warp_of_the_image(scene):
    image, points, triangles = scene
    a = np.array([[1.03, 0.02, -4.0], [-0.015, 0.97, 6.0]])
    moved = points @ a[:, :2].T + a[:, 2]
    out = PiecewiseAffineWarp(image, points, triangles).render(moved)
    expected = cv2.warpAffine(image, a, (512, 512), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    inside = _inside(moved[:40])
    assert np.abs(out.astype(int) - expected.astype(int))[inside].max() <= 1


def test_the_outside_of_the_mesh_is_unchanged_and_a_local_move_stays_local(scene):
    image, points, triangles = scene
    moved = points.copy()
    moved[60] += [3.0, -2.0]
    out = PiecewiseAffineWarp(image, points, triangles).render(moved)
    outside = ~_inside(points[:40], shrink=1)
    np.testing.assert_array_equal(out[outside], image[outside])
    changed = np.argwhere(np.any(out != image, axis=2))
    assert len(changed) and np.linalg.norm(changed[:, ::-1] - points[60], axis=1).max() < 120


def test_bad_meshes_are_clear_errors(scene):
    image, points, triangles = scene
    with pytest.raises(InputError, match="outside"):
        PiecewiseAffineWarp(image, points, triangles + len(points))
    warp = PiecewiseAffineWarp(image, points, triangles)
    with pytest.raises(InputError, match="finite"):
        warp.render(np.full_like(points, np.nan))
    with pytest.raises(InputError, match="finite"):
        warp.render(points[:10])
