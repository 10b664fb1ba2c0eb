"""The photometric data term: a cost-only evaluation agrees with the full one; shading models."""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.capture.mesh_model import MeshModel
from nodeflow_capture.capture.photometric import (
    DATA_TERMS,
    data_cost,
    data_terms,
    frame_stack,
    make_reference,
    sample_residuals,
)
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
    cost, _, bands, seen = data_terms(model, [ref], stack, x, term, "planar", occlusion=(2.0, 5.0))
    cost2, grad2, trace, seen2 = data_terms(model, [ref], stack, x, term, "planar", occlusion=(2.0, 5.0),
                                            derivatives=False)
    assert grad2 is None and np.isclose(cost2, cost, rtol=1e-12)
    assert np.allclose(seen2, seen)
    diagonal = bands[model.bandwidth].sum()
    assert np.isclose(trace, diagonal, rtol=1e-9)


def test_a_start_s_samples_reused_give_the_same_terms_and_those_elsewhere_do_not():
    model, ref, stack, x = _setting()
    term = DATA_TERMS["per_pixel"]
    prior = np.linspace(0.2, 1.0, len(MESH.triangles))
    fresh = data_terms(model, [ref], stack, x, term, "planar", occlusion=(2.0, 5.0), prior=prior)
    here = sample_residuals([ref], stack, x, "planar", prior)
    reused = data_terms(model, [ref], stack, x, term, "planar", occlusion=(2.0, 5.0), prior=prior,
                        sampled=here)
    assert reused[0] == fresh[0]
    assert all(np.array_equal(a, b) for a, b in zip(reused[1:], fresh[1:], strict=True))
    elsewhere = sample_residuals([ref], stack, x + 1.0, "planar", prior)
    assert data_terms(model, [ref], stack, x, term, "planar", occlusion=(2.0, 5.0), prior=prior,
                      sampled=elsewhere)[0] != fresh[0]


def test_a_term_without_a_trace_always_gives_its_derivatives():
    model, ref, stack, x = _setting()
    _, grad, bands, _ = data_terms(model, [ref], stack, x, DATA_TERMS["triangle_sum"], "global",
                                      derivatives=False)
    assert grad is not None and bands.shape == (model.bandwidth + 1, model.n)


def test_a_large_face_is_sampled_more_sparsely_up_to_the_pixel_limit():
    image, _ = load_face("astronaut", None)
    frame = Frame(0, 0.0, image)
    every = make_reference(frame, MESH.vertices, MESH.triangles, step=1)
    quarter = len(every.intensity) // 4
    capped = make_reference(frame, MESH.vertices, MESH.triangles, step=1, max_pixels=quarter)
    assert len(capped.intensity) <= quarter * 1.05
    assert len(capped.intensity) >= len(every.intensity) // 12


def test_a_light_across_the_face_is_matched_by_the_planar_shading():
    """A gain ramp left to right: the planar model explains it, one gain and bias per frame does not
    (a hand is not explained away: tests/nodes/test_occlusion.py)."""
    image, _ = load_face("astronaut", None)
    ref = make_reference(Frame(0, 0.0, image), MESH.vertices, MESH.triangles, step=2)
    x = MESH.vertices.astype(np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    ramp = 0.7 + 0.6 * (np.arange(image.shape[1]) - lo[0]) / (hi[0] - lo[0])
    lit = np.clip(image.astype(np.float64) * ramp[None, :, None], 0, 255).astype(np.uint8)
    stack = frame_stack(Frame(1, 1 / 30, lit))
    term = DATA_TERMS["per_pixel"]
    def cost(stack, shading):
        return data_cost([ref], [s.residual for s in sample_residuals([ref], stack, x, shading)], term)

    plain = cost(frame_stack(Frame(1, 1 / 30, image)), "global")
    planar, single = cost(stack, "planar"), cost(stack, "global")
    assert single > 20 * max(plain, 1.0) and planar < 0.1 * single


def _hand_over_the_left(share: float, gain: float = 1.0):
    """The astronaut (times ``gain``, noise 2 gray levels) with a textured hand over the left
    ``share`` of the face; the reference, the positions, the frame stack and the hand's triangles."""
    image, _ = load_face("astronaut", None)
    ref = make_reference(Frame(0, 0.0, image), MESH.vertices, MESH.triangles, step=2)
    x = MESH.vertices.astype(np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    cut = lo[0] + share * (hi[0] - lo[0])
    rng = np.random.default_rng(0)
    frame = image.astype(np.float64) * gain + rng.normal(0, 2.0, image.shape)
    texture = cv2.GaussianBlur(rng.normal(0, 1, image.shape[:2]).astype(np.float32), (0, 0), 2.0)
    left = np.arange(image.shape[1]) < cut
    frame[:, left] = (140.0 + 14.0 * texture / texture.std())[:, left, None]
    stack = frame_stack(Frame(1, 1 / 30, np.clip(frame, 0, 255).astype(np.uint8)))
    hand = MESH.vertices[MESH.triangles].mean(axis=1)[:, 0] < cut
    return ref, x, stack, hand


def test_the_previous_frame_s_shading_stands_in_for_the_pixels_it_found_covered():
    """A hand over 45 % of the face that the previous frame marked (visibility 0.1 there): with the
    previous frame's gain and bias weighing for the covered pixels the planes stay where they were;
    on their own they lean towards the hand; a previous frame that saw no hand lets them lean most."""
    ref, x, stack, hand = _hand_over_the_left(0.45)
    prior = np.where(hand, 0.1, 1.0)
    same = [np.array([1.0, 0, 0, 0, 0, 0])]
    held = sample_residuals([ref], stack, x, "planar", prior, same, inertia=1.0)[0].shading
    alone = sample_residuals([ref], stack, x, "planar", prior, same, inertia=0.0)[0].shading
    unwarned = sample_residuals([ref], stack, x, "planar", np.ones(len(hand)), same, inertia=1.0)[0].shading
    lean = [float(np.abs(c[3:]).max()) for c in (held, alone, unwarned)]
    assert lean[0] < 0.25 * lean[1] and lean[1] < lean[2]
    assert abs(held[0] - 1.0) < 0.005


def test_a_clear_face_s_gain_change_is_followed_at_once():
    """No pixel covered on the previous frame: this frame's own fit, whatever the previous frame's."""
    ref, x, stack, _ = _hand_over_the_left(0.0, gain=1.05)
    previous = [np.array([1.0, 0, 0, 0, 0, 0])]
    prior = np.ones(len(MESH.triangles))
    shading = sample_residuals([ref], stack, x, "planar", prior, previous, inertia=1.0)[0].shading
    assert abs(shading[0] - 1 / 1.05) < 0.005
    alone = sample_residuals([ref], stack, x, "planar", prior, previous, inertia=0.0)[0].shading
    assert np.array_equal(shading, alone)
