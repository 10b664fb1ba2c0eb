"""Metrics: the formulas on arrays with known answers."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.evaluation.histogram import drift
from nodeflow_capture.metrics import Metrics
from nodeflow_capture.types import Mesh


def _streamed_jitter(trajectory: np.ndarray) -> float:
    """Jitter the Metrics node reports for a (T, V, 2) trajectory (V >= 44)."""
    v = trajectory.shape[1]
    mesh = Mesh(trajectory[0].astype(np.float32), np.zeros((1, 3), np.int32), np.arange(44))
    node = Metrics("m")
    node.open()
    for frame in trajectory:
        node.process(0, mesh=mesh, vertices=frame.astype(np.float32))
    assert node.summary()["frames"] == len(trajectory) and v >= 44
    return node.summary()["jitter_px"]


def test_jitter_is_zero_for_constant_velocity_and_known_for_alternation():
    base = np.random.default_rng(1).uniform(0, 100, (50, 2))
    steady = base[None] + np.arange(10)[:, None, None] * np.array([1.0, 2.0])
    assert abs(_streamed_jitter(steady)) < 1e-4
    alternating = np.repeat(base[None], 6, axis=0)
    alternating[1::2, :, 0] += 1.0
    assert np.isclose(_streamed_jitter(alternating), 2.0, atol=1e-4)


def test_drift_ratio():
    e = np.r_[np.full(20, 0.2), np.full(20, 0.6)]
    assert np.isclose(drift(e), 3.0)


def test_streaming_histogram_percentiles_match_exact_ones():
    from nodeflow_capture.evaluation.histogram import ErrorHistogram

    rng = np.random.default_rng(0)
    e = rng.gamma(2.0, 0.2, 50000)
    h = ErrorHistogram()
    for chunk in np.array_split(e, 37):
        h.add(chunk)
    assert abs(h.percentile(50) - np.median(e)) <= 0.0005
    assert abs(h.percentile(95) - np.percentile(e, 95)) <= 0.0005
    assert h.n == e.size and h.max == e.max()


def test_frames_with_a_folded_triangle_are_counted():
    rng = np.random.default_rng(2)
    corner = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]
    points = np.vstack([corner, rng.uniform(20, 90, (44, 2))]).astype(np.float32)
    mesh = Mesh(points, np.array([[0, 1, 2]], np.int32), np.arange(3, 47))
    node = Metrics("m")
    node.open()
    flipped = points.copy()
    flipped[2] = [0.0, -10.0]  # the triangle's orientation reversed
    for frame in (points, points + 1.0, flipped, points):
        node.process(0, mesh=mesh, vertices=frame)
    assert node.summary()["folded_valid_frames"] == 1


class _ShiftTruth:
    """Truth of a frame: every frame-0 point moved by ``shift`` px."""

    def __init__(self, t: int, shift: float):
        self.t, self.shift = t, shift

    def map(self, points0: np.ndarray) -> np.ndarray:
        return np.asarray(points0, np.float64) + self.shift


def test_the_vertices_under_the_covered_pixels_are_followed_after_the_occluder_leaves():
    rng = np.random.default_rng(3)
    points = rng.uniform(10, 90, (60, 2)).astype(np.float32)
    mesh = Mesh(points, np.zeros((1, 3), np.int32), np.arange(44))
    node = Metrics("m")
    node.open()
    left = points[:, 0] < 30
    mask = np.zeros((100, 100), bool)
    mask[:, :30] = True
    for t in range(20):
        tracked = points.copy()
        if 5 <= t < 14:
            tracked[left] += 3.0  # dragged while covered and for a few frames after
        node.process(0, mesh=mesh, vertices=tracked, truth=_ShiftTruth(t, 0.0),
                     covered=mask if t < 10 else np.zeros_like(mask))
    s = node.summary()["occlusion_recovery"]
    assert s["covered_vertices"] == int(left.sum()) and s["left_frame"] == 10
    assert s["frames_to_median_1px"] == 4 and s["median_px_10_frames_after"] is None  # frame 20 not tracked


def test_a_mesh_built_later_is_not_scored_against_the_first_frames_truth():
    """Ground truth maps frame-0 points: the vertices of a re-detected mesh are not such points."""
    rng = np.random.default_rng(4)
    points = rng.uniform(10, 90, (50, 2)).astype(np.float32)
    first = Mesh(points, np.zeros((1, 3), np.int32), np.arange(44))
    later = Mesh(points + 5.0, np.zeros((1, 3), np.int32), np.arange(44))  # same size, built on frame 3
    node = Metrics("m")
    node.open()
    for t in range(6):
        mesh = first if t < 3 else later
        node.process(0, mesh=mesh, vertices=mesh.vertices + 0.5, truth=_ShiftTruth(t, 0.0))
    s = node.summary()
    assert s["frames"] == 6 and s["frames_not_scored"] == 3
    assert len(s["per_frame_median_px"]) == 3 and np.isclose(s["vertex_error_px"]["median"], 0.5 * np.sqrt(2),
                                                             atol=1e-3)
    assert s["jitter_px"] == 0.0  # each mesh's own trajectories: still, no jump at the re-detection
