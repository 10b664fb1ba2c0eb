"""A hand over the face: the capture stays valid, marks what is covered, is not dragged far, recovers."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from nodeflow_capture.synthetic_face import SyntheticFace

from nodeflow.cli import main
from tests.nodes.test_graphs import GRAPHS

GRAPH = """name: occluded
nodes:
  src: {{type: SyntheticFace, params: {{frames: 120, occluder: true}}}}
  init: {{type: MarkupSelect, inputs: {{landmarks: src.first_landmarks}}}}
  capture:
    include: {core}
    inputs: {{frame: src.frame, init: init.points}}
  metrics:
    type: Metrics
    inputs: {{mesh: capture.mesh@latest, vertices: capture.vertices, truth: src.truth}}
  out:
    type: CaptureWriter
    params: {{csv: null, source_video: null, video: null}}
    inputs: {{frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             vertex_error: metrics.vertex_error, visibility: capture.visibility}}
"""


@pytest.fixture(scope="module")
def occluded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("occluded")
    graph = folder / "occluded.yaml"
    graph.write_text(GRAPH.format(core=GRAPHS / "capture_core.yaml"))
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(graph), "-o", str(folder / "run"), "--no-progress"]) == 0
    capture = np.load(folder / "run" / "capture.npz")
    src = SyntheticFace("s", SyntheticFace.Params(frames=120, occluder=True))
    src.open()
    covered = np.zeros(capture["vertex_error"].shape, bool)
    for _, packet in src.packets():
        if "covered" in packet:
            xy = np.rint(packet["truth"].map(capture["reference_vertices"])).astype(int)
            xy = np.clip(xy, 0, [639, 479])
            covered[packet["frame"].index] = packet["covered"][xy[:, 1], xy[:, 0]]
    return capture, covered


def test_the_face_stays_valid_and_covered_vertices_are_marked(occluded):
    capture, covered = occluded
    assert capture["valid"].all(), "a partly covered face is still a face"
    visibility = capture["visibility"]
    assert np.mean(visibility[covered] < 0.5) > 0.85
    assert np.mean(visibility[~covered] < 0.5) < 0.1


def test_visible_vertices_are_not_dragged_and_covered_ones_come_back(occluded):
    capture, covered = occluded
    error = capture["vertex_error"]
    assert np.median(error[~covered]) < 0.3
    assert np.percentile(error[~covered], 95) < 6.0
    gone = np.flatnonzero(covered.any(axis=1)).max() + 10
    once = covered.any(axis=0)
    assert np.median(error[gone, once]) < 0.3
    assert np.percentile(error[gone, once], 95) < 3.0
