"""Landmarks68Writer: OpenFace's CSV layout, landmarks carried by the mesh close to the true ones."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.io.landmarks import read_pts
from nodeflow_capture.landmarks68_writer import OPENFACE_HEADER

from nodeflow.graph import load_graph
from nodeflow.node import RunContext
from nodeflow.stream import StreamRunner

from .test_graphs import GRAPHS

GRAPH = """
nodes:
  src: {type: SyntheticFace, params: {frames: 15, cut_at: 11}}
  init: {type: MarkupSelect, inputs: {landmarks: src.first_landmarks}}
  capture:
    include: CORE
    inputs: {frame: src.frame, init: init.points}
  landmarks:
    type: Landmarks68Writer
    params: {pts_dir: pts}
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             landmarks: src.first_landmarks@latest, confidence: capture.confidence}
outputs: {truth: src.landmarks}
"""


def test_openface_layout_and_accuracy_against_the_true_landmarks(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(GRAPH.replace("CORE", str(GRAPHS / "capture_core.yaml")))
    graph = load_graph(path, out_dir=tmp_path, allow_any_include=True)
    runner = StreamRunner(graph, RunContext(tmp_path))
    truth = [outs.get("truth", np.full((68, 2), np.nan)) for _, outs in runner.run()]
    lines = (tmp_path / "landmarks68.csv").read_text().splitlines()
    assert lines[0].split(",") == OPENFACE_HEADER
    table = np.loadtxt(tmp_path / "landmarks68.csv", delimiter=",", skiprows=1)
    assert table.shape == (15, 4 + 136)
    np.testing.assert_array_equal(table[:, 0], np.arange(1, 16))
    success = table[:, 3].astype(bool)
    assert success[:11].all() and not success[12:].any()
    points = np.stack([table[:, 4:72], table[:, 72:]], axis=-1)
    assert np.isnan(points[~success]).all()
    error = np.linalg.norm(points[:11] - np.stack(truth[:11]), axis=2)
    assert np.nanmedian(error) < 1.0 and np.isfinite(points[:11]).mean() > 0.95
    assert 0 < table[0, 2] <= 1
    np.testing.assert_allclose(read_pts(tmp_path / "pts" / "frame_00005.pts"), points[5], atol=1e-3)
    assert not (tmp_path / "pts" / "frame_00013.pts").exists()
