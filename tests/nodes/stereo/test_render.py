"""The software renderer is exact: a textured plane renders as its homography; hidden faces stay hidden."""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.geometry import project
from nodeflow_capture.stereo.render import rasterise, shade


def _plane_mesh(n: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 200 x 160 mm plane at z = 500 mm, tilted, as a grid mesh, and texture coordinates (1 px per mm)."""
    u, v = np.meshgrid(np.linspace(0, 200, n), np.linspace(0, 160, n))
    uv = np.column_stack([u.ravel(), v.ravel()])
    tilt = np.deg2rad(20)
    xyz = np.column_stack([uv[:, 0] - 100, uv[:, 1] - 80, np.zeros(len(uv))])
    xyz = xyz @ np.array([[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]]).T
    xyz[:, 2] += 500
    quads = [
        (r * n + c, r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1)
        for r in range(n - 1)
        for c in range(n - 1)
    ]
    tris = np.array([t for a, b, c, d in quads for t in ((a, c, b), (b, c, d))])
    return xyz, tris, uv.astype(np.float32)


def test_a_textured_plane_renders_as_its_homography():
    k = np.array([[800.0, 0, 319.5], [0, 800.0, 239.5], [0, 0, 1]])
    xyz, tris, uv = _plane_mesh()
    rng = np.random.default_rng(0)
    texture = cv2.GaussianBlur(rng.uniform(0, 255, (161, 201, 3)).astype(np.float32), (0, 0), 2.0)
    fragments = rasterise(k, xyz, tris, (640, 480))
    assert len(np.unique(fragments.triangle)) > 0.9 * len(tris)
    image = shade(fragments, tris, uv, texture, np.zeros((480, 640, 3), np.float32))
    corners = np.array([0, 11, 132, 143])
    homography = cv2.getPerspectiveTransform(uv[corners], project(k, xyz[corners]).astype(np.float32))
    expected = cv2.warpPerspective(texture, homography, (640, 480), flags=cv2.INTER_LINEAR)
    inside = cv2.erode((fragments.triangle >= 0).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    assert np.abs(image[inside] - expected[inside]).max() < 1.0


def test_back_faces_and_the_far_side_are_hidden():
    k = np.array([[500.0, 0, 99.5], [0, 500.0, 99.5], [0, 0, 1]])
    near = np.array([[-20.0, -20, 400], [20, -20, 400], [0, 20, 400]])
    far = near + [0, 0, 200]
    vertices = np.vstack([near, far])
    facing = np.array([[0, 2, 1], [3, 5, 4]])
    fragments = rasterise(k, vertices, facing, (200, 200))
    assert set(np.unique(fragments.triangle)) == {-1, 0}
    assert (fragments.triangle[100, 100]) == 0
    backwards = rasterise(k, vertices, facing[:, ::-1], (200, 200))
    assert set(np.unique(backwards.triangle)) == {-1}
