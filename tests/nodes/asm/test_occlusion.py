"""Occluded training faces and the covered classifier: the occluders, the fits, and the shipped model
telling a hand over the astronaut's mouth from the rest of her face."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.asm.fit import fit_asm
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.occlusion import (
    covered_labels,
    logistic_calibration,
    occlude,
    occluder_mask,
    occluder_texture,
    train_covered_classifier,
)
from nodeflow_capture.asm.shape_model import Similarity
from nodeflow_capture.occluder import HandOccluder

DATA = Path(__file__).resolve().parents[3] / "nodes" / "data"


def _face_points() -> np.ndarray:
    return np.asarray(json.loads((DATA / "astronaut_68.json").read_text())["points"], np.float64)


def test_occluders_cover_part_of_the_face_never_all_of_it_and_blend_within_range():
    points = _face_points()
    points = points - points.mean(axis=0) + 120
    rng = np.random.default_rng(0)
    shares = []
    sources = [rng.uniform(0, 255, (240, 240)).astype(np.float32)]
    for _ in range(200):
        alpha = occluder_mask(rng, 240, points)
        assert alpha.dtype == np.float32 and alpha.min() >= 0 and alpha.max() <= 1
        shares.append(covered_labels(alpha, points).mean())
        out = occlude(np.full((240, 240), 100, np.float32), alpha, occluder_texture(rng, 240, sources))
        assert out.shape == (240, 240) and out.min() >= 0 and out.max() <= 255
    shares = np.asarray(shares)
    assert 0.1 < shares.mean() < 0.5
    assert (shares == 0).mean() < 0.15 and shares.max() < 1


def test_logistic_calibration_recovers_scale_and_bias():
    rng = np.random.default_rng(1)
    z = rng.normal(size=(20000, 3))
    labels = rng.random(z.shape) < 1 / (1 + np.exp(-(np.array([2.0, 0.5, 4.0]) * z - [1.0, 0.0, 2.0])))
    scale, bias = logistic_calibration(z, labels)
    np.testing.assert_allclose(scale, [2.0, 0.5, 4.0], rtol=0.1)
    np.testing.assert_allclose(bias, [-1.0, 0.0, -2.0], atol=0.12)


def test_the_classifier_uses_the_neighbours_descriptors_of_a_covered_region():
    """A region covered at once shows in every descriptor of it; a point's own is noisy."""
    rng = np.random.default_rng(2)
    s, n, d = 6000, 10, 6
    region = rng.random(s) < 0.3
    covered = np.zeros((s, n), bool)
    covered[:, :4] = region[:, None]
    features = rng.normal(size=(s, n, d)).astype(np.float32)
    features[:, :4, 0] += 1.8 * region[:, None]
    classifier = train_covered_classifier(features[:5000], covered[:5000])
    p = np.stack([classifier.probability(f) for f in features[5000:]])
    truth = covered[5000:]
    assert p.shape == truth.shape and (p > 0.5)[truth].mean() > 0.9
    assert (p > 0.5)[~truth].mean() < 0.05


def test_the_shipped_model_finds_the_points_a_hand_covers():
    """The test's hand (:class:`HandOccluder`, not one of training's occluders) over the astronaut's
    mouth: its points are found covered, the eyes and brows are not, and the fit still puts the
    covered mouth near where it is on the uncovered photo."""
    model = ASMModel.load()
    assert model.covered is not None
    gray = cv2.imread(str(DATA / "astronaut.png"), cv2.IMREAD_GRAYSCALE)
    truth = _face_points()
    hand = HandOccluder(truth, 100)
    t = 45
    image = hand.draw(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR).astype(np.float32), t)
    covered_gray = cv2.cvtColor(np.clip(image, 0, 255).astype(np.uint8), cv2.COLOR_BGR2GRAY)
    under = covered_labels(hand.mask(t, gray.shape).astype(np.float32), truth)
    assert under[48:68].mean() > 0.8 and not under[17:27].any() and not under[36:48].any()
    centre = truth.mean(axis=0)
    start = Similarity(1.05, 0.05, np.zeros(2)).apply(truth - centre) + centre + [4, -3]
    clean = fit_asm(model, gray, start)
    fit = fit_asm(model, covered_gray, start)
    assert fit.covered.shape == (68,)
    eyes_and_brows = np.r_[17:27, 36:48]
    assert fit.covered[under].mean() > 0.6 and fit.covered[eyes_and_brows].max() < 0.2
    assert clean.covered.mean() < 0.05
    iod = np.linalg.norm(clean.points[36] - clean.points[45])
    assert np.linalg.norm(fit.points[under] - clean.points[under], axis=1).mean() < 0.06 * iod
