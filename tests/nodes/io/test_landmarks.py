"""Landmark files: .pts, JSON, CSV, and clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.landmarks import read_landmarks


def test_formats(tmp_path):
    pts = np.arange(136, dtype=float).reshape(68, 2)
    body = "\n".join(f"{x} {y}" for x, y in pts)
    (tmp_path / "a.pts").write_text(f"version: 1\nn_points: 68\n{{\n{body}\n}}\n")
    (tmp_path / "a.json").write_text(json.dumps({"points": pts.tolist()}))
    (tmp_path / "a.csv").write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in pts))
    for ext in ("pts", "json", "csv"):
        np.testing.assert_array_equal(read_landmarks(tmp_path / f"a.{ext}"), pts)


def test_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_landmarks(tmp_path / "none.pts")
    bad = tmp_path / "bad.pts"
    bad.write_text("version: 1\nn_points: 68\n{\n1 2\n}\n")
    with pytest.raises(InputError, match=r"bad\.pts: header says 68 points but the file has 1"):
        read_landmarks(bad)
    nan = tmp_path / "nan.json"
    nan.write_text('[[1, NaN]]')
    with pytest.raises(InputError, match="NaN"):
        read_landmarks(nan)
    with pytest.raises(InputError, match="unknown landmarks format"):
        (tmp_path / "x.txt").write_text("1 2")
        read_landmarks(tmp_path / "x.txt")


def test_pts_files_are_written_and_read_back(tmp_path):
    from nodeflow_capture.io.landmarks import read_pts, write_pts

    points = np.array([[1.5, 2.25], [300.125, 40.0], [np.nan, np.nan]])
    write_pts(tmp_path / "a.pts", points)
    text = (tmp_path / "a.pts").read_text()
    assert text.startswith("version: 1\nn_points: 3\n{\n") and text.endswith("}\n")
    np.testing.assert_allclose(read_pts(tmp_path / "a.pts"), points, atol=1e-3)
