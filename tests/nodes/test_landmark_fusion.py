"""LandmarkFusion: the tracked mesh moved by the landmark estimate's lasting offset, fold-free."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.folds import folded
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.face_images import load_face, place_face
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.landmark_fusion import LandmarkFusion
from nodeflow_capture.markup import load_markup

BGR, LM = load_face("astronaut", None)
_, LM = place_face(BGR, LM, 640, 480, 250)
MESH = build_mesh(load_markup("capture44").select(LM), load_markup("capture44"), 250)
FEATURES = MESH.vertices[MESH.feature_index].astype(np.float64)


def run(node: LandmarkFusion, frames: int, bias: np.ndarray, mesh=MESH, **inputs) -> np.ndarray:
    out = None
    for t in range(frames):
        out = node.process(t, mesh=mesh, vertices=mesh.vertices, anchor=FEATURES + bias, **inputs)["fused"]
    return out


def test_a_lasting_offset_of_the_estimate_moves_the_mesh_to_it():
    bias = np.zeros_like(FEATURES)
    bias[:, 1] = 3.0  # the first frame's fit 3 px too high
    node = LandmarkFusion("fusion")
    node.open()
    first = node.process(0, mesh=MESH, vertices=MESH.vertices, anchor=FEATURES + bias)["fused"]
    np.testing.assert_allclose(first[MESH.feature_index] - FEATURES, 0.2 * bias, atol=1e-4)  # float32 out
    out = run(node, 30, bias)
    np.testing.assert_allclose(out[MESH.feature_index] - FEATURES, bias, atol=0.01)
    np.testing.assert_allclose(out - MESH.vertices, np.broadcast_to([0.0, 3.0], out.shape), atol=0.05)


def test_a_new_mesh_starts_from_no_offset_and_debias_passes_through():
    node = LandmarkFusion("fusion")
    node.open()
    run(node, 10, np.full_like(FEATURES, 4.0))
    other = build_mesh(FEATURES, load_markup("capture44"), 250)
    out = node.process(10, mesh=other, vertices=other.vertices, anchor=FEATURES)["fused"]
    np.testing.assert_allclose(out, other.vertices, atol=1e-4)
    keep = LandmarkFusion("fusion", LandmarkFusion.Params(debias=True))
    keep.open()
    assert run(keep, 5, np.full_like(FEATURES, 4.0)) is MESH.vertices


def test_covered_or_untrusted_points_keep_their_offset():
    node = LandmarkFusion("fusion")
    node.open()
    visibility = np.ones(MESH.n_vertices)
    visibility[MESH.feature_index[:10]] = 0.0
    confidence = np.ones(len(FEATURES))
    confidence[10:20] = 0.0
    out = run(node, 20, np.full_like(FEATURES, 2.0), visibility=visibility, anchor_confidence=confidence)
    moved = out[MESH.feature_index] - FEATURES
    np.testing.assert_allclose(moved[20:], 2.0, atol=0.05)
    # the covered and untrusted points learnt nothing: they move only with the fold guard's shortening
    assert np.abs(moved[:20]).max() < 0.1


def test_an_offset_that_would_fold_the_mesh_is_shortened():
    bias = np.zeros_like(FEATURES)
    bias[0] = [0.0, 80.0]  # one jaw point's estimate far below its neighbours
    node = LandmarkFusion("fusion", LandmarkFusion.Params(rate=1.0))
    node.open()
    out = run(node, 3, bias)
    areas = signed_areas(MESH.vertices, MESH.triangles)
    assert not folded(out, MESH.triangles, areas).any()
    assert np.abs(out - MESH.vertices).max() > 1.0  # moved, though not all the way
