"""The shipped graphs validate, and the demo runs end to end with its outputs."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph

GRAPHS = Path(__file__).resolve().parents[2] / "graphs"


def test_shipped_graphs_validate(tmp_path):
    pts = tmp_path / "p.json"
    pts.write_text(json.dumps({"points": [[1.0, 1.0]] * 68}))
    load_graph(GRAPHS / "demo.yaml")
    load_graph(GRAPHS / "capture2d.yaml", inputs={"video": "clip.mp4", "points": str(pts)})
    load_graph(GRAPHS / "capture2d.yaml", inputs={"video": "clip.mp4"})
    load_graph(GRAPHS / "example.yaml")
    load_graph(GRAPHS / "demo_stereo.yaml")
    load_graph(GRAPHS / "retarget2d.yaml", inputs={"video": "clip.mp4"})
    load_graph(GRAPHS / "retarget3d.yaml", inputs={"video": "clip.mp4"})


def test_demo_runs_and_writes_capture_outputs(tmp_path):
    graph = load_graph(GRAPHS / "demo.yaml", inputs={"frames": 20}, out_dir=tmp_path)
    outcome = run_graph(graph, tmp_path, progress=False)
    assert outcome.status == "ok", outcome.error
    cap = np.load(tmp_path / "capture.npz")
    t = cap["vertices"].shape[0]
    assert t == 20 and cap["vertices"].dtype == np.float32 and cap["valid"].all()
    assert cap["feature_points"].shape == (20, 44, 2) and cap["triangles"].shape[1] == 3
    np.testing.assert_array_equal(cap["frame_index"], np.arange(20))
    rows = (tmp_path / "capture.csv").read_text().splitlines()
    assert len(rows) == 21 and rows[0].startswith("frame,time_s,valid,confidence,x_0,y_0")
    video = cv2.VideoCapture(str(tmp_path / "overlay.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 20
    assert cap["vertex_error"].shape == cap["vertices"].shape[:2]
    assert cap["feature_confidence"].shape == (20, 44)
    np.testing.assert_array_equal(cap["vertices"][:, cap["feature_index"]], cap["feature_points"])
    assert int(cv2.VideoCapture(str(tmp_path / "source.mp4")).get(cv2.CAP_PROP_FRAME_COUNT)) == 20
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["vertex_error_px"]["median"] < 0.5
    assert any("vertex error median" in line for line in outcome.report)
    videos = sorted(tmp_path.glob("*.mp4"))
    assert {v.name for v in videos} == {"overlay.mp4", "source.mp4", "cartoon.mp4", "side_by_side.mp4"}
    for video in videos:
        assert _video_codec(video) == ("h264", "yuv420p", 20), video.name


def _video_codec(path):
    """(codec, pixel format, decoded frames) of a video file, decoded with PyAV."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = sum(1 for _ in container.decode(stream))
        return stream.codec_context.name, stream.codec_context.pix_fmt, frames


def test_shipped_graphs_conform_to_the_generated_schema():
    import jsonschema
    import yaml

    from nodeflow import REGISTRY
    from nodeflow.schema import graph_schema

    validator = jsonschema.Draft202012Validator(graph_schema(REGISTRY))
    for path in sorted(GRAPHS.rglob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        if "sweep" in doc:
            continue
        errors = [e.message for e in validator.iter_errors(doc)]
        assert errors == [], (path.name, errors[:3])


def test_a_cut_to_a_scene_without_a_face_is_declared_lost(tmp_path):
    graph = load_graph(GRAPHS / "demo.yaml", inputs={"frames": 40}, overrides=["src.cut_at=25"],
                       out_dir=tmp_path)
    outcome = run_graph(graph, tmp_path, progress=False)
    assert outcome.status == "ok", outcome.error
    valid = np.load(tmp_path / "capture.npz")["valid"]
    assert valid[:25].all()
    assert not valid[28:].any() and np.flatnonzero(~valid)[0] <= 27
