"""LaplacianInit: eq. 8 operator, Dirichlet constraints, exactness on affine motion."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from nodeflow_capture.capture.harmonic import HarmonicSolver, laplace_beltrami
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.face_images import load_face, place_face
from nodeflow_capture.geometry import cross2, signed_areas
from nodeflow_capture.laplacian_init import LaplacianInit
from nodeflow_capture.markup import load_markup

BGR, LM = load_face("astronaut", None)
_, LM = place_face(BGR, LM, 640, 480, 250)
POINTS = load_markup("capture44").select(LM)
MESH = build_mesh(POINTS, load_markup("capture44"), 250)


def test_operator_is_the_cotangent_laplacian_with_voronoi_areas():
    lap, mass = laplace_beltrami(MESH.vertices, MESH.triangles)
    np.testing.assert_allclose(np.asarray(lap.sum(axis=1)).ravel(), 0, atol=1e-9)
    assert (lap - lap.T).count_nonzero() == 0
    i, j = MESH.triangles[0, 0], MESH.triangles[0, 1]
    v = MESH.vertices.astype(np.float64)
    cots = []
    for t in MESH.triangles:
        if i in t and j in t:
            k = next(x for x in t if x not in (i, j))
            a, b = v[i] - v[k], v[j] - v[k]
            cots.append(np.dot(a, b) / abs(cross2(a, b)))
    assert np.isclose(lap[i, j], 0.5 * sum(cots))
    total = signed_areas(v, MESH.triangles).sum()
    assert np.isclose(mass.diagonal().sum(), total)


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(0.9, 1.1), st.floats(-20, 20), st.floats(-20, 20))
def test_affine_feature_motion_moves_every_vertex_affinely(angle, scale, tx, ty):
    a = scale * np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    v = MESH.vertices.astype(np.float64)
    target = v @ a.T + [tx, ty]
    d = HarmonicSolver(MESH).displacement(target[MESH.feature_index] - v[MESH.feature_index])
    np.testing.assert_allclose(v + d, target, atol=1e-6)


def test_zero_motion_gives_zero_displacement_and_constraints_hold():
    solver = HarmonicSolver(MESH)
    np.testing.assert_array_equal(solver.displacement(np.zeros((44, 2))), 0)
    rng = np.random.default_rng(0)
    dh = rng.normal(0, 3, (44, 2))
    d = solver.displacement(dh)
    np.testing.assert_allclose(d[MESH.feature_index], dh)
    lap, _ = laplace_beltrami(MESH.vertices, MESH.triangles)
    np.testing.assert_allclose((lap @ d)[solver.free], 0, atol=1e-8)


def test_node_uses_base_and_factorises_once():
    node = LaplacianInit("init")
    node.open()
    out0 = node.process(0, mesh=MESH, points=POINTS)["vertices"]
    np.testing.assert_allclose(out0, MESH.vertices, atol=1e-4)
    solver = node._solver
    moved = POINTS + np.float32([2.0, -1.0])
    out1 = node.process(1, mesh=MESH, points=moved, base=out0)["vertices"]
    np.testing.assert_allclose(out1, MESH.vertices + np.float32([2.0, -1.0]), atol=1e-4)
    assert node._solver is solver
