"""Procrustes alignment and the point distribution model."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.asm.dataset import find_faces, split
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.shape_model import ShapeModel, Similarity, align_similarity, procrustes
from nodeflow_capture.geometry import rms_radius


def _shapes(rng, n=200, points=20, modes=3):
    base = rng.normal(size=(points, 2)) * 10
    directions = rng.normal(size=(modes, points, 2))
    weights = rng.normal(size=(n, modes)) * [3.0, 2.0, 1.0][:modes]
    shapes = base + np.einsum("sm,mpk->spk", weights, directions)
    poses = [Similarity(rng.uniform(0.5, 2), rng.uniform(-0.5, 0.5), rng.normal(size=2) * 50)
             for _ in range(n)]
    return np.stack([p.apply(s) for p, s in zip(poses, shapes, strict=True)])


def test_align_similarity_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(30, 2))
    truth = Similarity(1.7, 0.4, np.array([3.0, -2.0]))
    found = align_similarity(src, truth.apply(src))
    assert found.scale == pytest.approx(1.7) and found.angle == pytest.approx(0.4)
    np.testing.assert_allclose(found.shift, truth.shift, atol=1e-9)
    np.testing.assert_allclose(found.invert(truth.apply(src)), src, atol=1e-9)


def test_procrustes_mean_has_the_reference_radius_and_removes_pose():
    shapes = _shapes(np.random.default_rng(1))
    mean, aligned = procrustes(shapes, 40.0)
    assert rms_radius(mean) == pytest.approx(40.0)
    assert np.abs(mean.mean(axis=0)).max() < 1e-9
    assert np.std([rms_radius(a) for a in aligned]) < 0.1 * 40


def test_pdm_reconstructs_training_shapes_within_the_kept_variance():
    shapes = _shapes(np.random.default_rng(2))
    model, aligned = ShapeModel.train(shapes, 40.0, 0.95, limit=10.0)
    dev = (aligned - model.mean).reshape(len(shapes), -1)
    residual = dev - dev @ model.modes @ model.modes.T
    share_lost = np.sum(residual**2) / np.sum(dev**2)
    assert share_lost <= 0.05 + 1e-9
    pose, b = model.fit(shapes[0])
    error = np.sqrt(np.mean(np.sum((model.image_shape(pose, b) - shapes[0]) ** 2, axis=1)))
    assert error < 0.15 * rms_radius(shapes[0])


def test_the_fit_alternates_pose_and_constrained_parameters_as_written_out():
    """ShapeModel.fit (complex arithmetic) equals the alternation spelled out with real arrays."""
    rng = np.random.default_rng(5)
    model, _ = ShapeModel.train(_shapes(rng), 40.0, 0.95, limit=2.0)

    def spelled_out(target, weights, b, iterations):
        b = np.zeros(model.n_modes) if b is None else b
        pose = align_similarity(model.shape(b), target, weights)
        for _ in range(iterations):
            pose = align_similarity(model.shape(b), target, weights)
            b = model.constrain(model.params(pose.invert(target)))
        return pose, b

    for trial in range(30):
        target = _shapes(rng, n=1)[0] + rng.normal(0, 2, (20, 2))
        weights = rng.uniform(0.1, 1.0, 20) if trial % 2 else None
        b0 = rng.normal(size=model.n_modes) if trial % 3 == 0 else None
        iterations = (4, 2, 1, 0)[trial % 4]
        (p1, b1), (p2, b2) = spelled_out(target, weights, b0, iterations), model.fit(target, weights, b0,
                                                                                    iterations)
        np.testing.assert_allclose(b2, b1, atol=1e-9)
        assert p2.scale == pytest.approx(p1.scale) and p2.angle == pytest.approx(p1.angle)
        np.testing.assert_allclose(p2.shift, p1.shift, atol=1e-8)


def test_constrain_limits_each_parameter_to_its_bound():
    model = ShapeModel(np.zeros((3, 2)), np.eye(6)[:, :2], np.array([4.0, 1.0]), limit=3.0)
    np.testing.assert_allclose(model.constrain(np.array([100.0, -100.0])), [6.0, -3.0])


def test_pdm_of_the_shared_training_faces_keeps_its_variance(shared_data):
    from nodeflow_capture.io.landmarks import read_pts

    train, _ = split(find_faces(shared_data / "faces68" / "train"))
    shapes = np.stack([read_pts(f.points_path) for f in train[:300]])
    model, aligned = ShapeModel.train(shapes, 40.0, 0.98)
    dev = (aligned - model.mean).reshape(len(shapes), -1)
    residual = dev - dev @ model.modes @ model.modes.T
    assert np.sum(residual**2) / np.sum(dev**2) <= 0.02 + 1e-9
    assert 5 <= model.n_modes <= 60


def test_composed_similarities_apply_one_after_the_other():
    rng = np.random.default_rng(3)
    first = Similarity(1.3, 2.9, np.array([4.0, -2.0]))
    second = Similarity(0.7, 1.1, np.array([-1.0, 5.0]))
    points = rng.normal(size=(9, 2))
    composed = second.after(first)
    np.testing.assert_allclose(composed.apply(points), second.apply(first.apply(points)), atol=1e-12)
    assert -np.pi < composed.angle <= np.pi


def test_the_fit_of_a_similarity_of_a_shape_is_that_similarity_of_its_fit():
    model = ASMModel.load()
    box = model.box_shapes["frontal"]
    pose, b = model.frontal_fit
    move = Similarity(83.0, -0.4, np.array([310.0, 190.0]))
    moved_pose, moved_b = model.shape_model.fit(move.apply(box))
    np.testing.assert_allclose(moved_b, b, atol=1e-9 * np.abs(b).max())
    expected = move.after(pose)
    assert moved_pose.scale == pytest.approx(expected.scale, rel=1e-12)
    assert moved_pose.angle == pytest.approx(expected.angle, abs=1e-12)
    np.testing.assert_allclose(moved_pose.shift, expected.shift, atol=1e-9)
