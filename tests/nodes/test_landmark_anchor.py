"""LandmarkAnchor: a per-frame landmark fit from the tracked pose that finds the face from an offset start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.track import fit_tracked
from nodeflow_capture.landmark_anchor import LandmarkAnchor
from nodeflow_capture.markup import load_markup
from nodeflow_capture.synthetic_face import SyntheticFace


@pytest.fixture(scope="module")
def clip(shared_data):
    image = shared_data / "faces68" / "train" / "afw" / "1130084326_1.jpg"
    src = SyntheticFace("s", SyntheticFace.Params(frames=3, image=str(image)))
    src.open()
    return [out for _, out in src.packets()]


def _anchor(**params) -> LandmarkAnchor:
    node = LandmarkAnchor("anchor", LandmarkAnchor.Params(**params))
    node.open()
    return node


def test_the_fit_finds_the_face_from_a_shifted_and_scaled_start(clip):
    markup = load_markup("capture44")
    truth = markup.select(clip[1]["landmarks"]).astype(np.float64)
    iod = np.linalg.norm(clip[1]["landmarks"][36] - clip[1]["landmarks"][45])
    centre = truth.mean(axis=0)
    start = (centre + 1.08 * (truth - centre) + [0.08 * iod, -0.06 * iod]).astype(np.float32)
    node = _anchor()
    node.process(0, frame=clip[0]["frame"], init=markup.select(clip[0]["landmarks"]))
    out = node.process(1, frame=clip[1]["frame"], points=start)
    from_truth = node.process(2, frame=clip[1]["frame"], points=truth.astype(np.float32))["anchor"]

    def nme(points):
        return np.linalg.norm(points - truth, axis=1).mean() / iod

    assert nme(start) > 0.10
    assert nme(out["anchor"]) < 0.55 * nme(start)
    assert nme(out["anchor"]) < nme(from_truth) + 0.025, "about where a fit from the true pose lands"
    assert out["score"] < 1.2


def test_the_fit_s_68_landmarks_come_with_the_anchor_the_jaw_trusted_as_the_contour(clip):
    markup = load_markup("capture44")
    node = _anchor()
    node.process(0, frame=clip[0]["frame"], init=markup.select(clip[0]["landmarks"]))
    out = node.process(1, frame=clip[1]["frame"], points=markup.select(clip[1]["landmarks"]))
    assert out["fit68"].shape == (68, 2) and out["fit68_confidence"].shape == (68,)
    np.testing.assert_allclose(markup.select(out["fit68"]), out["anchor"], atol=1e-3)
    iod = np.linalg.norm(clip[1]["landmarks"][36] - clip[1]["landmarks"][45])
    assert np.linalg.norm(out["fit68"] - clip[1]["landmarks"], axis=1).mean() < 0.1 * iod
    contour = out["confidence"][np.array([g == "jaw" for g in markup.group_of_points()])]
    assert np.all(out["fit68_confidence"][:17] <= contour.max() + 1e-6)
    assert out["fit68_confidence"][17:].mean() > out["fit68_confidence"][:17].mean()


def test_init_points_are_the_anchor_and_debias_keeps_their_offset(clip):
    markup = load_markup("capture44")
    init = markup.select(clip[0]["landmarks"]) + np.float32([3.0, 0.0])
    plain, kept = _anchor(), _anchor(debias=True)
    for node in (plain, kept):
        assert np.array_equal(node.process(0, frame=clip[0]["frame"], init=init)["anchor"], init)
    tracked = markup.select(clip[1]["landmarks"])
    a = plain.process(1, frame=clip[1]["frame"], points=tracked)["anchor"]
    b = kept.process(1, frame=clip[1]["frame"], points=tracked)["anchor"]
    selection = markup.select(np.eye(68), np.float64)
    fit0 = selection @ fit_tracked(ASMModel.load(), clip[0]["frame"].gray_u8, init, selection).points
    offset = init - fit0
    assert np.abs(offset.mean(axis=0) - [3.0, 0.0]).max() < 2.0
    # the offset moves with the face: by the affine map from the first fit to this one
    coef, *_ = np.linalg.lstsq(np.c_[fit0, np.ones(len(fit0))], a.astype(np.float64), rcond=None)
    assert np.allclose(b - a, offset @ coef[:2], atol=1e-3)


def test_variant_none_is_the_papers_pure_tracking(clip):
    node = _anchor(variant="none")
    assert node.process(0, frame=clip[0]["frame"], points=np.zeros((44, 2), np.float32)) is None


def test_a_detection_near_the_face_restarts_a_chain_that_went_wrong(clip):
    markup = load_markup("capture44")
    truth = markup.select(clip[1]["landmarks"]).astype(np.float64)
    iod = np.linalg.norm(clip[1]["landmarks"][36] - clip[1]["landmarks"][45])
    unchecked, checked = _anchor(check_every=0), _anchor(check_every=1)
    for node in (unchecked, checked):
        node.process(0, frame=clip[0]["frame"], init=markup.select(clip[0]["landmarks"]))
    off = (truth + [0.35 * iod, 0.25 * iod]).astype(np.float32)  # the tracked points have left the face
    lost = unchecked.process(1, frame=clip[1]["frame"], points=off)["anchor"]
    back = checked.process(1, frame=clip[1]["frame"], points=off)["anchor"]
    assert np.linalg.norm(lost - truth, axis=1).mean() / iod > 0.15
    assert np.linalg.norm(back - truth, axis=1).mean() / iod < 0.08


def test_a_detection_whose_fit_matches_worse_does_not_restart_a_chain_on_the_face(clip):
    markup = load_markup("capture44")
    truth = markup.select(clip[1]["landmarks"]).astype(np.float32)
    iod = np.linalg.norm(clip[1]["landmarks"][36] - clip[1]["landmarks"][45])
    node = _anchor(check_every=1)
    node.process(0, frame=clip[0]["frame"], init=markup.select(clip[0]["landmarks"]))
    found = node._detector.frontal_near(clip[1]["frame"].gray_u8, truth)
    assert found, "the face itself is detected"
    box = found[0].box
    beside = dataclasses.replace(found[0], box=(box[0] + 0.9 * box[2], box[1] - 0.5 * box[3], *box[2:]))
    node._detector.frontal_near = lambda gray, points: [beside]  # a false face beside the real one
    out = node.process(1, frame=clip[1]["frame"], points=truth)
    assert np.linalg.norm(out["anchor"] - truth, axis=1).mean() / iod < 0.08
    assert out["score"] < 1.2


def test_the_contour_is_trusted_only_where_both_the_tracked_points_and_the_fit_look_frontal(clip):
    markup = load_markup("capture44")
    frontal = markup.select(clip[0]["landmarks"]).astype(np.float64)
    node = _anchor()
    nose, left, right = node._turn_points
    frontal[nose] -= node._turn(frontal) * (frontal[right] - frontal[left])  # this photo's face is turned
    assert node._turn(frontal) == pytest.approx(0.0, abs=1e-9)
    turned = frontal.copy()
    turned[nose] += 0.3 * (frontal[right] - frontal[left])  # the nose tip a 30° turn's way along the eye line
    contour = node._contour
    assert node._turn(turned) - node._turn(frontal) == pytest.approx(0.3)
    alone = node._contour_confidence(frontal)
    assert alone > 0.5 * node.params.contour_confidence
    for points, fit in ((frontal, turned), (turned, frontal)):
        assert node._contour_confidence(points, fit) < 0.05 * alone
    confidence = node._confidence(node._contour_confidence(frontal, turned))
    assert np.all(confidence[~contour] == 1.0)
    np.testing.assert_allclose(confidence[contour], node._contour_confidence(frontal, turned), rtol=1e-6)
