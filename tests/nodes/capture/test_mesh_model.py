"""The mesh tracker's harmonic smoothness: free on affine motion, restoring on a dragged boundary."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from nodeflow_capture.capture.mesh_model import MeshModel, boundary_affine_rows, boundary_vertices

from tests.nodes.capture.test_folds import MESH

AFFINE = np.array([[1.1, 0.25], [-0.2, 0.9]]), np.array([12.0, -7.0])


def test_boundary_rows_vanish_on_affine_maps_and_see_a_moved_vertex():
    v = MESH.vertices.astype(np.float64)
    boundary = boundary_vertices(MESH.triangles)
    rows = boundary_affine_rows(v, MESH.edges, boundary)
    assert rows.shape == (len(boundary), len(v)), "every boundary vertex of this mesh has a row"
    a, t = AFFINE
    assert np.abs(rows @ (v @ a.T + t)).max() < 1e-8
    moved = v.copy()
    moved[boundary[3]] += [4.0, -3.0]
    assert np.linalg.norm(rows @ moved, axis=1).max() > 4.0


def test_a_vertex_its_neighbours_cannot_reproduce_gets_no_row():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    edges = np.array([[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]])
    rows = boundary_affine_rows(v, edges, np.arange(4))
    assert rows.shape == (2, 4), "the corners 0 and 3 have two neighbours each: no row"
    assert isinstance(rows, sp.csr_matrix)


def test_the_harmonic_smoothness_pulls_a_dragged_boundary_vertex_back_far_harder_with_boundary_rows():
    v = MESH.vertices.astype(np.float64)
    a, t = AFFINE
    x = v @ a.T + t
    dragged = x.copy()
    k = boundary_vertices(MESH.triangles)[5]
    dragged[k] += [5.0, 2.0]
    pulls = []
    for weight in (1.0, 0.0):
        model = MeshModel(MESH, boundary_shape=weight)
        cost_affine, _, _ = model.smooth_harmonic(x, x, 0.0)
        assert cost_affine < 1e-8, "affine motion is free"
        # the frame before was dragged already: the motion term sees nothing, the deformation rows do
        _, grad, _ = model.smooth_harmonic(dragged, dragged, 0.0)
        pulls.append(-grad.reshape(-1, 2)[k])
    with_rows, without = pulls
    assert with_rows @ [5.0, 2.0] < 0 and without @ [5.0, 2.0] < 0, "both pull back"
    assert np.linalg.norm(with_rows) > 5 * np.linalg.norm(without)
