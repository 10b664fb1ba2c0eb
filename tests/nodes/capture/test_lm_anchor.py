"""The landmark anchor term of the mesh tracker: free within its slack, Cauchy beyond, exact gradient."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.lm import anchor_term
from nodeflow_capture.capture.mesh_model import MeshModel

from tests.nodes.capture.test_folds import MESH


def test_no_cost_within_the_slack_and_a_pull_beyond():
    model = MeshModel(MESH)
    x = MESH.vertices.astype(np.float64)
    anchor = x[MESH.feature_index] + [1.0, 0.0]
    cost, grad, diag = anchor_term(model, x, anchor, slack=2.0, width=5.0)
    assert cost == 0 and not grad.any() and not diag.any()
    cost, grad, diag = anchor_term(model, x, anchor + [3.0, 0.0], slack=2.0, width=5.0)
    assert cost > 0 and (grad[2 * MESH.feature_index] < 0).all()  # descent moves x towards +x
    free = np.setdiff1d(np.arange(MESH.n_vertices), MESH.feature_index)
    assert not grad[2 * free].any() and (diag[2 * MESH.feature_index] > 0).all()


def test_gradient_matches_finite_differences():
    model = MeshModel(MESH)
    rng = np.random.default_rng(3)
    x = MESH.vertices.astype(np.float64) + rng.normal(0, 2, (MESH.n_vertices, 2))
    anchor = MESH.vertices[MESH.feature_index] + rng.normal(0, 6, (len(MESH.feature_index), 2))
    _, grad, _ = anchor_term(model, x, anchor, slack=2.0, width=5.0)
    h = 1e-6
    for k in 2 * MESH.feature_index[:6]:
        xp, xm = x.ravel().copy(), x.ravel().copy()
        xp[k] += h
        xm[k] -= h
        numeric = (anchor_term(model, xp.reshape(-1, 2), anchor, 2.0, 5.0)[0]
                   - anchor_term(model, xm.reshape(-1, 2), anchor, 2.0, 5.0)[0]) / (2 * h)
        assert abs(numeric - 2 * grad[k]) < 1e-5 * max(1.0, abs(numeric))
