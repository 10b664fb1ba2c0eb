"""PointsInFrame: first-frame points outside the image are an error (all) or clipped and reported (some)."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.points_in_frame import PointsInFrame, clip_to_frame, outside_frame
from nodeflow_capture.types import Frame

from nodeflow.cli import main
from nodeflow.errors import UserError

from .test_graphs import GRAPHS


def _node():
    node = PointsInFrame("init")
    node.open()
    return node


def _frame():
    return Frame(0, 0.0, np.zeros((360, 640, 3), np.uint8))


def test_points_inside_pass_unchanged():
    points = np.array([[10, 20], [639, 359], [0, 0]], np.float32)
    out = _node().process(0, points, _frame())
    np.testing.assert_array_equal(out["points"], points)
    assert not out["clipped"].any()


def test_some_points_outside_are_clipped_and_reported():
    node = _node()
    points = np.array([[10, 20], [-500, 100], [700, 400], [320, 180]], np.float32)
    out = node.process(0, points, _frame())
    np.testing.assert_array_equal(out["clipped"], [False, True, True, False])
    np.testing.assert_array_equal(out["points"], [[10, 20], [0, 100], [639, 359], [320, 180]])
    assert node.run.report == ["init: 2 of 4 first-frame points lay outside the 640x360 frame and were "
                               "moved onto its border (points 1, 2)"]


def test_all_points_outside_is_a_clear_error():
    with pytest.raises(UserError, match=r"all 2 first-frame points lie outside the 640x360 frame "
                                        r"\(x 1000..1200, y 10..20 px\)"):
        _node().process(0, np.array([[1000, 10], [1200, 20]], np.float32), _frame())
    with pytest.raises(UserError, match="points 1 are not finite"):
        _node().process(0, np.array([[10, 10], [np.nan, 20]], np.float32), _frame())


def test_helpers():
    inside = outside_frame(np.array([[0.0, 0.0], [-0.1, 5], [5, 10]]), (10, 10))
    assert inside.tolist() == [False, True, True]
    np.testing.assert_array_equal(clip_to_frame(np.array([[-3.0, 12.0]]), (10, 20)), [[0, 9]])


def test_a_capture_from_points_for_another_image_size_ends_with_a_message(shared_data, tmp_path, capsys):
    points = tmp_path / "far.json"
    points.write_text('{"points": ' + str([[2000.0 + i, 1500.0 + i] for i in range(44)]) + "}")
    video = shared_data / "video" / "single_face.mp4"
    code = main(["run", str(GRAPHS / "capture2d.yaml"), "-i", f"video={video}", "-i", f"points={points}",
                 "-o", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "all 44 first-frame points lie outside the 640x360 frame" in err
    assert "Traceback" not in err and "negative dimensions" not in err
