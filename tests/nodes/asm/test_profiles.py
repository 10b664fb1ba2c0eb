"""Profile sampling and search: a known edge displacement is found along the normal and in 2D."""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.asm.patches import gradient_patches, sample_grids, search_patches, train_patch_model
from nodeflow_capture.asm.profiles import profiles_at, search_offsets, train_profile_model


def _disc(radius: float, centre=(100.0, 100.0), size=200) -> np.ndarray:
    yy, xx = np.mgrid[:size, :size]
    img = np.where(np.hypot(xx - centre[0], yy - centre[1]) < radius, 200.0, 60.0).astype(np.float32)
    return cv2.GaussianBlur(img, (0, 0), 1.5)


def _circle(radius, n=24, centre=(100.0, 100.0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.column_stack([np.cos(t), np.sin(t)]) * radius + centre
    return pts, np.column_stack([np.cos(t), np.sin(t)])


def test_profiles_ignore_brightness_and_contrast():
    img = _disc(40)
    pts, normals = _circle(40)
    a = profiles_at(img, pts, normals, 5)
    b = profiles_at(img * 0.5 + 30, pts, normals, 5)
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_1d_search_finds_an_edge_moved_along_the_normal():
    rng = np.random.default_rng(0)
    train = [profiles_at(_disc(r), *_circle(r), 5) for r in rng.uniform(35, 45, 40)]
    mean, inv_cov = train_profile_model(np.asarray(train), 0.05)
    img = _disc(43)
    pts, normals = _circle(40)
    offsets, _ = search_offsets(img, pts, normals, mean, inv_cov, reach=5)
    assert np.median(offsets) == 3


def test_2d_search_finds_a_corner_moved_in_both_directions():
    def square(x0, y0):
        img = np.full((120, 120), 50.0, np.float32)
        img[y0:, x0:] = 220.0
        return cv2.GaussianBlur(img, (0, 0), 1.0)

    pts = np.array([[60.0, 60.0]])
    descs = [gradient_patches(sample_grids(square(60 + dx, 60 + dy), pts + [dx, dy], 0.0, 5), 4)[:, 0, 0]
             for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    model = train_patch_model(np.asarray(descs), 8, 0.05)
    moves, _ = search_patches(square(62, 59), pts, 0.0, model, 4, 3)
    np.testing.assert_allclose(moves[0], [2, -1], atol=0.5)
