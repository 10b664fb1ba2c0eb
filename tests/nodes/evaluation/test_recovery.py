"""Occlusion recovery: the error of the vertices an occluder covered, after it leaves."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.evaluation.recovery import OcclusionRecovery, covered_points


def test_covered_points_reads_the_mask_at_rounded_positions_and_nothing_outside():
    mask = np.zeros((10, 20), bool)
    mask[2:5, 3:8] = True
    xy = np.array([[3.4, 2.4], [7.6, 4.0], [2.4, 3.0], [np.nan, 3.0], [-1.0, 3.0], [25.0, 3.0]])
    assert covered_points(mask, xy).tolist() == [True, False, False, False, False, False]


def _clip(errors_after: list[float], lost_before_leaving: bool = False) -> OcclusionRecovery:
    """Four vertices; vertex 0 and 1 covered on frames 3-5; their error after it left is given."""
    r = OcclusionRecovery(4)
    for t in range(12 + len(errors_after)):
        covering = 3 <= t <= 5
        if lost_before_leaving and t > 4:
            break
        error = np.array([0.1, 0.1, 0.2, 0.2])
        if t >= 6:
            error[:2] = errors_after[t - 6] if t - 6 < len(errors_after) else 0.1
        elif covering:
            error[:2] = 9.0
        r.add(t, error, np.array([covering, covering, False, False]))
    return r


def test_recovery_figures_come_from_the_covered_vertices_after_the_last_covered_frame():
    after = [5.0, 3.0, 2.0, 0.9] + [0.5] * 8
    s = _clip(after).summary()
    assert s["covered_vertices"] == 2 and s["left_frame"] == 6
    assert s["frames_to_median_1px"] == 3  # 0.9 px on the 4th frame after it left
    assert np.isclose(s["median_px_10_frames_after"], 0.5) and np.isclose(s["p95_px_10_frames_after"], 0.5)
    assert s["frames_tracked_after"] == len(after) + 12 - 6


def test_a_clip_lost_before_the_occluder_left_has_no_recovery_figures():
    s = _clip([0.5] * 12, lost_before_leaving=True).summary()
    assert s["frames_tracked_after"] == 0
    assert s["median_px_10_frames_after"] is None and s["frames_to_median_1px"] is None


def test_no_covered_vertex_no_summary():
    r = OcclusionRecovery(3)
    r.add(0, np.zeros(3), np.zeros(3, bool))
    assert r.summary() is None
