"""The photometric data term: a cost-only evaluation agrees with the full one."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.mesh_model import MeshModel
from nodeflow_capture.capture.photometric import DATA_TERMS, data_terms, frame_stack, make_reference
from nodeflow_capture.face_images import load_face
from nodeflow_capture.types import Frame

from tests.nodes.capture.test_folds import MESH


def _setting():
    image, _ = load_face("astronaut", None)
    frame = Frame(0, 0.0, image)
    ref = make_reference(frame, MESH.vertices, MESH.triangles, step=2)
    moved = Frame(1, 1 / 30, np.roll(image, (1, 2), axis=(0, 1)))
    x = MESH.vertices.astype(np.float64) + np.random.default_rng(0).normal(0, 0.5, (MESH.n_vertices, 2))
    return MeshModel(MESH), ref, frame_stack(moved), x


def test_the_cost_only_evaluation_gives_the_same_cost_and_the_hessian_trace():
    model, ref, stack, x = _setting()
    term = DATA_TERMS["per_pixel"]
    cost, _, blocks, seen = data_terms(model, [ref], stack, x, term, True, occlusion=(2.0, 5.0))
    cost2, grad2, trace, seen2 = data_terms(model, [ref], stack, x, term, True, occlusion=(2.0, 5.0),
                                            derivatives=False)
    assert grad2 is None and np.isclose(cost2, cost, rtol=1e-12)
    assert np.allclose(seen2, seen)
    diagonal = np.trace(blocks, axis1=1, axis2=2).sum()
    assert np.isclose(trace, diagonal, rtol=1e-9)


def test_a_term_without_a_trace_always_gives_its_derivatives():
    model, ref, stack, x = _setting()
    _, grad, blocks, _ = data_terms(model, [ref], stack, x, DATA_TERMS["triangle_sum"], True,
                                       derivatives=False)
    assert grad is not None and blocks.shape == (len(MESH.triangles), 6, 6)


def test_a_large_face_is_sampled_more_sparsely_up_to_the_pixel_limit():
    image, _ = load_face("astronaut", None)
    frame = Frame(0, 0.0, image)
    every = make_reference(frame, MESH.vertices, MESH.triangles, step=1)
    quarter = len(every.intensity) // 4
    capped = make_reference(frame, MESH.vertices, MESH.triangles, step=1, max_pixels=quarter)
    assert len(capped.intensity) <= quarter * 1.05
    assert len(capped.intensity) >= len(every.intensity) // 12
