"""TrackingMonitor: a frame is valid only when the mesh is whole, on the face and where the landmarks are."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.tracking_monitor import TrackingMonitor

from tests.nodes.capture.test_folds import MESH


def _monitor() -> TrackingMonitor:
    node = TrackingMonitor("monitor", TrackingMonitor.Params())
    node.open()
    return node


def _step(node, t, vertices, **extra):
    return node.process(t, mesh=MESH, vertices=vertices.astype(np.float32), residual=10.0, **extra)


def test_a_mesh_on_the_landmarks_stays_valid():
    node = _monitor()
    v = MESH.vertices.astype(np.float64)
    for t in range(5):
        moved = v + [2.0 * t, -t]
        out = _step(node, t, moved, anchor=moved[MESH.feature_index] + 0.5, anchor_score=0.5)
        assert out["valid"] and not out["lost"] and out["reason"] == ""


def test_a_mesh_that_folds_is_declared_lost_and_stays_lost_until_a_new_mesh():
    node = _monitor()
    v = MESH.vertices.astype(np.float64)
    assert _step(node, 0, v)["valid"]
    t = MESH.triangles[len(MESH.triangles) // 2]
    bad = v.copy()
    bad[t[0]] = bad[t[1]] + (bad[t[1]] - bad[t[0]]) + (bad[t[2]] - bad[t[0]])
    out = _step(node, 1, bad)
    assert not out["valid"] and out["lost"] and out["reason"] == "folded triangle"
    assert "valid_vertices" not in out
    assert not _step(node, 2, v)["valid"], "lost until a re-detection brings a new mesh"


def test_disagreeing_with_the_landmark_fit_is_lost():
    node = _monitor()
    v = MESH.vertices.astype(np.float64)
    assert _step(node, 0, v, anchor=v[MESH.feature_index])["valid"]
    out = _step(node, 1, v, anchor=v[MESH.feature_index] + [25.0, 0.0])
    assert not out["valid"] and "disagree" in out["reason"]


def test_only_the_points_the_landmark_fit_trusts_are_compared():
    """A turned face: the fit's contour points (low confidence) sit on the silhouette, the rest agree."""
    v = MESH.vertices.astype(np.float64)
    anchor = v[MESH.feature_index].copy()
    contour = np.arange(15)  # the jaw points of capture44 come first
    anchor[contour] += [25.0, 0.0]
    anchor[15:22] += [25.0, 0.0]  # with these, more than half the points disagree
    trust = np.ones(len(anchor), np.float32)
    trust[contour] = 0.1
    assert not _step(_monitor(), 0, v, anchor=anchor)["valid"]
    assert _step(_monitor(), 0, v, anchor=anchor, anchor_confidence=trust)["valid"]
    anchor[22:30] += [25.0, 0.0]  # now most trusted points disagree too
    assert not _step(_monitor(), 0, v, anchor=anchor, anchor_confidence=trust)["valid"]


def test_no_face_under_the_mesh_is_lost():
    node = _monitor()
    v = MESH.vertices.astype(np.float64)
    out = _step(node, 0, v, anchor=v[MESH.feature_index], anchor_score=3.0)
    assert not out["valid"] and "no face" in out["reason"]


def test_a_hand_over_part_of_the_face_is_not_taken_for_no_face():
    """The fit's patches under a hand score high; the face check scores the points the mesh sees."""
    v = MESH.vertices.astype(np.float64)
    anchor = v[MESH.feature_index]
    scores = np.full(len(anchor), 0.6, np.float32)
    covered = np.arange(len(anchor)) >= len(anchor) - 14  # the last points (the mouth) under the hand
    scores[covered] = 3.0
    visibility = np.ones(len(v), np.float32)
    visibility[MESH.feature_index[covered]] = 0.1
    assert scores.mean() > TrackingMonitor.Params().max_anchor_score
    assert not _step(_monitor(), 0, v, anchor=anchor, anchor_score=float(scores.mean()))["valid"]
    out = _step(_monitor(), 0, v, anchor=anchor, anchor_score=float(scores.mean()),
                anchor_point_scores=scores, visibility=visibility)
    assert out["valid"], out["reason"]
    scores[:] = 3.0  # what the mesh sees is no face either
    out = _step(_monitor(), 0, v, anchor=anchor, anchor_point_scores=scores, visibility=visibility)
    assert not out["valid"] and "no face" in out["reason"]


def test_the_face_check_scores_the_points_that_clearly_match_not_a_half_marked_hand():
    """A hand close to the skin's colour is only half marked (visibility ~0.6): its patches do not
    decide whether there is a face under the mesh."""
    v = MESH.vertices.astype(np.float64)
    anchor = v[MESH.feature_index]
    scores = np.full(len(anchor), 0.6, np.float32)
    edge = np.arange(len(anchor)) >= len(anchor) - 14
    scores[edge] = 3.0
    visibility = np.ones(len(v), np.float32)
    visibility[MESH.feature_index[edge]] = 0.6
    out = _step(_monitor(), 0, v, anchor=anchor, anchor_point_scores=scores, visibility=visibility)
    assert out["valid"], out["reason"]
    loose = TrackingMonitor("monitor", TrackingMonitor.Params(face_check_visibility=0.5))
    loose.open()
    out = _step(loose, 0, v, anchor=anchor, anchor_point_scores=scores, visibility=visibility)
    assert not out["valid"] and "no face" in out["reason"]


def test_the_visible_score_falls_back_to_all_points_when_few_are_visible():
    from nodeflow_capture.tracking_monitor import visible_score

    scores = np.array([1.0, 1.0, 1.0, 5.0])
    assert visible_score(scores, np.array([1.0, 1.0, 1.0, 0.0])) == 1.0
    assert visible_score(scores, np.array([0.0, 0.0, 0.0, 0.0])) == 2.0


def test_covered_points_are_left_out_of_the_disagreement():
    """Under a hand the landmark fit is a guess: where the mesh sees no face it is not compared."""
    v = MESH.vertices.astype(np.float64)
    anchor = v[MESH.feature_index].copy()
    covered = np.arange(len(anchor)) >= len(anchor) - 24  # more than half the points under the hand
    anchor[covered] += [25.0, 0.0]
    visibility = np.ones(len(v), np.float32)
    assert not _step(_monitor(), 0, v, anchor=anchor, visibility=visibility)["valid"]
    visibility[MESH.feature_index[covered]] = 0.1
    assert _step(_monitor(), 0, v, anchor=anchor, visibility=visibility)["valid"]
