"""The mesh tracker's harmonic smoothness: free on affine motion, restoring on a dragged boundary."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from nodeflow_capture.capture.mesh_model import (
    CORNER_PAIRS,
    MeshModel,
    boundary_affine_rows,
    boundary_vertices,
)

from tests.nodes.capture.test_folds import MESH

AFFINE = np.array([[1.1, 0.25], [-0.2, 0.9]]), np.array([12.0, -7.0])


def test_boundary_rows_vanish_on_affine_maps_and_see_a_moved_vertex():
    v = MESH.vertices.astype(np.float64)
    boundary = boundary_vertices(MESH.triangles)
    rows, kept = boundary_affine_rows(v, MESH.edges, boundary)
    assert rows.shape == (len(boundary), len(v)), "every boundary vertex of this mesh has a row"
    assert (kept == boundary).all()
    a, t = AFFINE
    assert np.abs(rows @ (v @ a.T + t)).max() < 1e-8
    moved = v.copy()
    moved[boundary[3]] += [4.0, -3.0]
    assert np.linalg.norm(rows @ moved, axis=1).max() > 4.0


def test_a_vertex_its_neighbours_cannot_reproduce_gets_no_row():
    v = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    edges = np.array([[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]])
    rows, kept = boundary_affine_rows(v, edges, np.arange(4))
    assert rows.shape == (2, 4), "the corners 0 and 3 have two neighbours each: no row"
    assert kept.tolist() == [1, 2]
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


def _relief(v: np.ndarray) -> np.ndarray:
    """(V,) a nose-like bump over a curved face, px: a depth with a parallax to leave free."""
    nose = MESH.vertices[MESH.feature_index[30]]
    r = np.linalg.norm(v - v.mean(axis=0), axis=1)
    return 30.0 * np.exp(-0.5 * np.sum((v - nose) ** 2, axis=1) / 15.0**2) - 0.002 * r**2


def test_with_a_depth_the_harmonic_smoothness_leaves_its_share_of_a_turn_free():
    v = MESH.vertices.astype(np.float64)
    a, t = AFFINE
    z = _relief(v)
    turned = v @ a.T + t + np.outer(z, [0.08, -0.03])  # affine + depth x the turn's 2-vector
    model = MeshModel(MESH)
    full, _, _ = model.smooth_harmonic(turned, turned, 0.0)
    assert full > 0.1, "without a depth a turn's parallax costs"
    for share in (1.0, 0.5):
        model.set_parallax(z, share)
        cost, grad, _ = model.smooth_harmonic(turned, turned, 0.0)
        assert abs(cost - (1 - share) * full) < 1e-6 * full
        if share == 1.0:
            assert np.abs(grad).max() < 1e-6 * np.abs(model.harmonic_h @ (turned - v).ravel()).max()
    model.set_parallax(z, 1.0)
    assert abs(model.smooth_harmonic(turned, turned, 0.0, 0.5)[0] - 0.5 * full) < 1e-6 * full
    bumped = turned.copy()
    bumped[MESH.feature_index[30]] += [3.0, 0.0]  # the nose tip alone: not a turn
    alone = MeshModel(MESH).smooth_harmonic(bumped - turned + v, v, 0.0)[0]
    model.set_parallax(z, 1.0)
    assert model.smooth_harmonic(bumped, bumped, 0.0)[0] > 0.5 * alone > 0
    model.set_parallax(None)
    assert model.harmonic_downdate is None and model.smooth_harmonic(turned, turned, 0.0)[0] == full


def test_the_downdated_solve_matches_a_dense_solve():
    model = MeshModel(MESH)
    model.set_parallax(_relief(MESH.vertices.astype(np.float64)), 0.9)
    h = (model.harmonic_h + sp.identity(model.n) * 0.5).tocsr()
    d = 0.5 * model.harmonic_downdate / np.abs(model.harmonic_downdate).max()
    rhs = np.random.default_rng(0).normal(size=model.n)
    x = model.solve(model.to_bands(h), rhs, d)
    exact = np.linalg.solve(h.toarray() - d @ d.T, rhs)
    assert np.abs(x - exact).max() < 1e-3 * np.abs(exact).max()
    plain = model.solve(model.to_bands(h), rhs)
    assert np.abs(plain - np.linalg.solve(h.toarray(), rhs)).max() < 1e-3 * np.abs(exact).max()


def test_stiffened_rows_are_the_harmonic_smoothness_with_those_rows_weighted():
    model = MeshModel(MESH)
    v = MESH.vertices.astype(np.float64)
    model.set_parallax(_relief(v), 0.9)
    rng = np.random.default_rng(5)
    x, x_prev = v + rng.normal(0, 1.0, v.shape), v + rng.normal(0, 1.0, v.shape)
    weights = np.ones(MESH.n_vertices)
    weights[rng.choice(MESH.n_vertices, 20, replace=False)] = 7.0
    smooth, trace, downdate = model.stiffened_harmonic(weights)
    assert trace == model.harmonic_trace, "lam stays relative to the unweighted rows"
    rows = np.repeat(weights[model.harmonic_row_vertex], 2)
    interior = (model.harmonic.T @ sp.diags(rows) @ model.harmonic).tocsr()
    h = (interior + model.boundary_h).toarray()
    cost, grad, bands = smooth(x, x_prev, 0.0, 1.0)
    assert np.abs(bands - model.to_bands(sp.csr_matrix(h))).max() < 1e-9
    assert np.linalg.eigvalsh(h - downdate @ downdate.T).min() > -1e-9, "the downdate keeps it PSD"
    unweighted = MeshModel(MESH)  # without a depth: the plain quadratic form
    cost, grad, _ = unweighted.stiffened_harmonic(weights)[0](x, x_prev, 0.0)
    d1, d2 = (x - v).ravel(), (x - x_prev).ravel()
    assert np.isclose(cost, d1 @ interior @ d1 + d2 @ unweighted.boundary_h @ d2)
    assert np.allclose(grad, interior @ d1 + unweighted.boundary_h @ d2)
    same = model.stiffened_harmonic(np.ones(MESH.n_vertices))[0](x, x_prev, 0.0, 0.5)
    plain = model.smooth_harmonic(x, x_prev, 0.0, 0.5)
    assert np.isclose(same[0], plain[0]) and np.allclose(same[1], plain[1]) and np.allclose(same[2], plain[2])


def test_a_stiffened_patch_costs_its_weight_to_bend_and_nothing_to_move_affinely():
    model = MeshModel(MESH)
    v = MESH.vertices.astype(np.float64)
    a, t = AFFINE
    patch = np.linalg.norm(v - v.mean(axis=0), axis=1) < 25
    bent = v.copy()
    bent[patch] += [0.0, 3.0]  # the patch dragged against the face around it
    weights = np.where(patch, 7.0, 1.0)
    smooth = model.stiffened_harmonic(weights)[0]
    assert abs(smooth(v @ a.T + t, v @ a.T + t, 0.0)[0]) < 1e-9
    plain = model.smooth_harmonic(bent, bent, 0.0)[0]
    assert 2.0 * plain < smooth(bent, bent, 0.0)[0] < 7.0 * plain


def test_the_bands_summed_from_pair_moments_are_those_of_the_blocks_they_make():
    model = MeshModel(MESH)
    f = len(MESH.triangles)
    moments = np.random.default_rng(2).normal(size=(f, 6, 3))
    blocks = np.zeros((f, 6, 6))
    for p, (k, m) in enumerate(CORNER_PAIRS):
        for a in range(2):
            for b in range(2):
                value = moments[:, p, a + b]  # (gx², gx gy, gy²) by the two axes
                blocks[:, 2 * k + a, 2 * m + b] = value
                blocks[:, 2 * m + b, 2 * k + a] = value
    np.testing.assert_array_equal(model.moments_to_bands(moments), model.blocks_to_bands(blocks))


def test_a_solve_with_a_replaced_diagonal_leaves_the_bands_as_they_were():
    model = MeshModel(MESH)
    bands = model.to_bands((model.harmonic_h + sp.identity(model.n) * 0.5).tocsr())
    before = bands.copy()
    damped = 1.5 * bands[model.bandwidth] + 0.1
    rhs = np.random.default_rng(4).normal(size=model.n)
    replaced = bands.copy()
    replaced[model.bandwidth] = damped
    np.testing.assert_array_equal(model.solve(bands, rhs, diagonal=damped), model.solve(replaced, rhs))
    np.testing.assert_array_equal(bands, before)
