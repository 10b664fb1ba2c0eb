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


def test_a_lasting_offset_of_the_fit_moves_the_written_landmarks_and_debias_keeps_them(tmp_path):
    from nodeflow_capture.capture.meshing import build_mesh
    from nodeflow_capture.face_images import load_face, place_face
    from nodeflow_capture.landmarks68_writer import Landmarks68Writer
    from nodeflow_capture.markup import load_markup
    from nodeflow_capture.types import Frame

    _, landmarks = place_face(*load_face("astronaut", None), 640, 480, 250)
    mesh = build_mesh(load_markup("capture44").select(landmarks), load_markup("capture44"), 250)
    frame = Frame(0, 0.0, np.zeros((480, 640, 3), np.uint8))
    bias = np.zeros((68, 2), np.float32)
    bias[:17, 1] = 4.0  # the detection put the jaw 4 px too high; the per-frame fit does not
    written = {}
    for debias in (False, True):
        node = Landmarks68Writer("landmarks", Landmarks68Writer.Params(csv=f"l{debias}.csv", debias=debias),
                                 run=RunContext(tmp_path))
        node.open()
        for t in range(30):
            node.process(t, frame=frame, mesh=mesh, vertices=mesh.vertices, landmarks=landmarks,
                         fit=landmarks + bias)
        node.close()
        node.run.commit()
        row = np.loadtxt(tmp_path / f"l{debias}.csv", delimiter=",", skiprows=1)[-1]
        written[debias] = np.stack([row[4:72], row[72:]], axis=-1)
    carried = np.isfinite(written[True]).all(axis=1)
    assert carried.sum() > 60
    np.testing.assert_allclose(written[True][carried], landmarks[carried], atol=1e-2)
    np.testing.assert_allclose(written[False][carried], (landmarks + bias)[carried], atol=0.05)
