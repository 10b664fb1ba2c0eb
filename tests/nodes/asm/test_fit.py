"""Fitting with the shipped model: from a perturbed true shape back to the truth; speed recorded."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.asm.dataset import find_faces
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.evaluate import nme
from nodeflow_capture.asm.fit import fit_asm, start_shape
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.shape_model import Similarity


def _validation_faces(shared_data, model, count):
    held_out = set(model.meta["validation_faces"])
    return [f for f in find_faces(shared_data / "faces68" / "train") if f.name in held_out][:count]


def test_fitting_from_a_perturbed_true_shape_converges_back(shared_data):
    model = ASMModel.load()
    rng = np.random.default_rng(0)
    before, after = [], []
    for face in _validation_faces(shared_data, model, 12):
        gray, truth = face.load()
        centre = truth.mean(axis=0)
        move = Similarity(np.exp(rng.choice([-1, 1]) * 0.1), rng.choice([-1, 1]) * 0.1, np.zeros(2))
        start = move.apply(truth - centre) + centre + rng.choice([-1, 1], 2) * 6
        fit = fit_asm(model, gray, start)
        before.append(nme(start, truth).mean())
        after.append(nme(fit.points, truth).mean())
    assert np.median(before) > 0.09
    assert np.median(after) < 0.6 * np.median(before)
    assert np.median(after) < 0.07


def test_fitting_from_a_detection_and_the_fit_score_separates_faces_from_noise(shared_data):
    model = ASMModel.load()
    detector = FaceDetector()
    face_scores, errors = [], []
    for face in _validation_faces(shared_data, model, 8):
        gray, truth = face.load()
        detection = detector.detect(gray)
        if detection is None:
            continue
        fit = fit_asm(model, gray, start_shape(model, detection))
        face_scores.append(fit.score)
        errors.append(nme(fit.points, truth).mean())
        assert fit.points.shape == (68, 2) and fit.ms > 0
    assert len(errors) >= 6 and np.median(errors) < 0.08
    rng = np.random.default_rng(1)
    noise = rng.integers(0, 255, gray.shape, dtype=np.uint8)
    noise_fit = fit_asm(model, noise, start_shape(model, detection))
    assert noise_fit.score > np.median(face_scores)


def test_among_fallback_boxes_the_best_fit_is_kept_and_small_boxes_are_not_tried(shared_data):
    from dataclasses import replace

    from nodeflow_capture.asm.fit import best_fit

    model = ASMModel.load()
    detector = FaceDetector()
    checked, errors = 0, []
    for face in _validation_faces(shared_data, model, 10):
        gray, truth = face.load()
        true_box = detector.detect(gray)
        if true_box is None:
            continue
        x, y, w, h = true_box.box
        beside = replace(true_box, box=(x + 0.45 * w, y + 0.3 * h, w, h))
        small = replace(true_box, box=(x + 0.3 * w, y + 0.6 * h, 0.3 * w, 0.3 * h))
        chosen, fit, ms = best_fit(model, gray, [beside, small, true_box])
        alone = fit_asm(model, gray, start_shape(model, true_box))
        assert chosen is not small and ms > fit.ms
        assert fit.score <= alone.score + 1e-12
        checked += chosen is true_box
        errors.append(nme(fit.points, truth).mean())
    assert checked >= 6 and np.median(errors) < 0.08


def test_point_scores_are_high_where_a_hand_covers_the_landmarks(shared_data):
    """A textured patch pasted over the mouth: the mouth's landmarks score high, the eyes' do not."""
    model = ASMModel.load()
    rng = np.random.default_rng(2)
    mouth, eyes, raised = np.arange(48, 68), np.arange(36, 48), []
    for face in _validation_faces(shared_data, model, 6):
        gray, truth = face.load()
        fit = fit_asm(model, gray, truth)
        assert fit.point_scores.shape == (68,) and np.isclose(fit.score, fit.point_scores.mean())
        covered = gray.copy()
        x0, y0 = np.floor(truth[mouth].min(axis=0) - 4).astype(int)
        x1, y1 = np.ceil(truth[mouth].max(axis=0) + 4).astype(int)
        covered[y0:y1, x0:x1] = rng.integers(60, 200, (y1 - y0, x1 - x0), dtype=np.uint8)
        hand = fit_asm(model, covered, truth)
        raised.append(np.median(hand.point_scores[mouth]) / np.median(fit.point_scores[mouth]))
        assert np.median(hand.point_scores[mouth]) > 1.5 * np.median(hand.point_scores[eyes])
    assert np.median(raised) > 1.5
