"""The default 3D stylised head: its landmarks are exactly its first 68 vertices, on a clean surface."""

from __future__ import annotations

import igl
import numpy as np
from nodeflow_capture.retarget.head3d import landmarks_mm, stylised_head


def test_landmarks_are_vertices_and_the_mesh_is_about_the_asked_size():
    vertices, _, landmark_vertex, colours = stylised_head(5000)
    np.testing.assert_array_equal(landmark_vertex, np.arange(68))
    np.testing.assert_allclose(vertices[:68, :2], landmarks_mm())
    assert 4000 <= len(vertices) <= 6000
    assert colours.shape == (len(vertices), 3) and colours.dtype == np.uint8
    assert len(np.unique(colours, axis=0)) > 5


def test_the_surface_faces_the_viewer_and_is_manifold():
    vertices, triangles, _, _ = stylised_head(3000)
    normals = igl.per_face_normals(vertices, triangles, np.array([0.0, 0.0, 1.0]))
    assert (normals[:, 2] > 0).mean() > 0.99
    pairs = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges = np.sort(pairs, axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert counts.max() <= 2
    nose_tip = vertices[30]
    assert nose_tip[2] == vertices[:, 2].max() or nose_tip[2] > np.percentile(vertices[:, 2], 99)
