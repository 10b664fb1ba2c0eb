"""Folded triangles and the orientation-preserving step limit of the mesh tracker."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from nodeflow_capture.capture.folds import folded, limit_step
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.face_images import load_face
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.markup import load_markup

_, LANDMARKS = load_face("astronaut", None)
MESH = build_mesh(load_markup("capture44").select(LANDMARKS), load_markup("capture44"), 150)
AREAS = signed_areas(MESH.vertices, MESH.triangles)


def test_an_inverted_triangle_is_folded_and_the_mesh_itself_is_not():
    x = MESH.vertices.astype(np.float64)
    assert not folded(x, MESH.triangles, AREAS).any()
    t = MESH.triangles[10]
    y = x.copy()
    y[t[0]] = y[t[1]] + (y[t[1]] - y[t[0]]) + (y[t[2]] - y[t[0]])  # mirror the corner across the edge
    assert folded(y, MESH.triangles, AREAS)[10]
    assert folded(x, MESH.triangles, AREAS, min_ratio=1.01).all()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.5, 30.0))
def test_a_limited_step_never_folds_a_fold_free_mesh(seed, size):
    rng = np.random.default_rng(seed)
    x = MESH.vertices.astype(np.float64)
    step = rng.normal(0, size, x.shape)
    limited = limit_step(x, step, MESH.triangles, AREAS, 0.02)
    assert not folded(x + limited, MESH.triangles, AREAS, 0.02).any()
    ratio = np.linalg.norm(limited, axis=1) / np.linalg.norm(step, axis=1)
    assert (ratio <= 1 + 1e-12).all()


def test_a_step_that_folds_nothing_is_kept_whole():
    x = MESH.vertices.astype(np.float64)
    step = np.tile([3.0, -2.0], (len(x), 1))  # a translation
    assert np.array_equal(limit_step(x, step, MESH.triangles, AREAS, 0.02), step)
