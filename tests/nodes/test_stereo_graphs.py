"""Stereo capture end to end: the accuracy targets on SyntheticStereo, files and calibration, errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.synthetic_stereo import SyntheticStereo

from nodeflow.cli import main
from nodeflow.graph import load_graph
from nodeflow.node import RunContext
from nodeflow.runs import run_graph

GRAPHS = Path(__file__).resolve().parents[2] / "graphs"


def test_synthetic_stereo_meets_the_3d_accuracy_targets(tmp_path):
    """640x480, f 800 px, face at 600 mm, baseline 80 mm, 120 frames: median ≤ 1 mm, p95 ≤ 3 mm, ≤ 0.3 px."""
    graph = load_graph(
        GRAPHS / "demo_stereo.yaml", {"frames": 120}, ["out.video=null", "out.source_video=null"], tmp_path
    )
    outcome = run_graph(graph, tmp_path, progress=False)
    assert outcome.status == "ok", outcome.error
    metrics = json.loads((tmp_path / "metrics3d.json").read_text())
    assert metrics["vertex_error_mm"]["median"] <= 1.0
    assert metrics["vertex_error_mm"]["p95"] <= 3.0
    assert metrics["reprojection_error_px"]["mean"] <= 0.3
    capture = np.load(tmp_path / "capture.npz")
    assert capture["vertices3d"].shape == (120, capture["vertices"].shape[1], 3)
    assert capture["reprojection_error"].shape == capture["vertices"].shape[:2]
    assert len(list((tmp_path / "capture3d").glob("frame_*.ply"))) == 120
    StereoCalibration.load(tmp_path / "calibration.yaml")


@pytest.fixture(scope="module")
def stereo_files(tmp_path_factory):
    """20 frames of SyntheticStereo as two lossless videos, its calibration and first-frame landmarks."""
    folder = tmp_path_factory.mktemp("stereo_files")
    source = SyntheticStereo("src", SyntheticStereo.Params(frames=20), run=RunContext(out_dir=folder))
    source.open()
    source.run.commit()
    writers = [
        cv2.VideoWriter(str(folder / f"{side}.avi"), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (640, 480))
        for side in ("left", "right")
    ]
    truth = []
    for _, packet in source.packets():
        writers[0].write(packet["frame"].bgr)
        writers[1].write(packet["right"].bgr)
        truth.append(packet["truth"])
        if "first_landmarks" in packet:
            (folder / "first.json").write_text(json.dumps({"points": packet["first_landmarks"].tolist()}))
    for writer in writers:
        writer.release()
    return folder, truth


def test_capture3d_from_video_files_and_a_calibration_file(stereo_files, tmp_path):
    folder, truth = stereo_files
    code = main(
        [
            "run",
            str(GRAPHS / "capture3d.yaml"),
            "-i",
            f"video={folder / 'left.avi'}",
            "-i",
            f"right={folder / 'right.avi'}",
            "-i",
            f"calibration={folder / 'calibration.yaml'}",
            "-i",
            f"points={folder / 'first.json'}",
            "-i",
            "anchor_debias=true",
            "-o",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert code == 0
    capture = np.load(tmp_path / "capture.npz")
    assert capture["valid"].all()
    errors = [
        np.linalg.norm(capture["vertices3d"][t] - truth[t].map3d(capture["reference_vertices"]), axis=1)
        for t in range(20)
    ]
    assert np.median(errors) < 1.0
    assert np.nanmean(capture["reprojection_error"]) < 0.3


def test_a_calibration_for_another_image_size_is_a_clear_error(stereo_files, tmp_path, capsys):
    folder, _ = stereo_files
    calibration = StereoCalibration.load(folder / "calibration.yaml")
    small = StereoCalibration(
        calibration.K1,
        calibration.D1,
        calibration.K2,
        calibration.D2,
        calibration.R,
        calibration.T,
        (320, 240),
        0.0,
    )
    small.save(tmp_path / "small.yaml")
    code = main(
        [
            "run",
            str(GRAPHS / "capture3d.yaml"),
            "-i",
            f"video={folder / 'left.avi'}",
            "-i",
            f"right={folder / 'right.avi'}",
            "-i",
            f"calibration={tmp_path / 'small.yaml'}",
            "-i",
            f"points={folder / 'first.json'}",
            "-i",
            "anchor_debias=true",
            "-o",
            str(tmp_path / "out"),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code != 0 and "640x480 but the calibration is for 320x240" in err and "Traceback" not in err


def test_a_malformed_calibration_file_stops_the_graph_before_any_frame(stereo_files, tmp_path, capsys):
    folder, _ = stereo_files
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\nK1: 3\n")
    code = main(
        [
            "run",
            str(GRAPHS / "capture3d.yaml"),
            "-i",
            f"video={folder / 'left.avi'}",
            "-i",
            f"right={folder / 'right.avi'}",
            "-i",
            f"calibration={tmp_path / 'bad.yaml'}",
            "-o",
            str(tmp_path / "out"),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code != 0 and "bad.yaml" in err and "Traceback" not in err


def test_stereo_capture_resumes_in_3d_when_the_face_comes_back(tmp_path):
    """The face leaves both views for frames 12–16: no 3D there, and 3D again from the frame it returns."""
    source = SyntheticStereo(
        "src", SyntheticStereo.Params(frames=30, absent=(12, 17)), run=RunContext(out_dir=tmp_path)
    )
    source.open()
    source.run.commit()
    writers = [
        cv2.VideoWriter(str(tmp_path / f"{side}.avi"), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (640, 480))
        for side in ("left", "right")
    ]
    for _, packet in source.packets():
        writers[0].write(packet["frame"].bgr)
        writers[1].write(packet["right"].bgr)
    for writer in writers:
        writer.release()
    out = tmp_path / "run"
    code = main(
        [
            "run",
            str(GRAPHS / "capture3d.yaml"),
            "-i",
            f"video={tmp_path / 'left.avi'}",
            "-i",
            f"right={tmp_path / 'right.avi'}",
            "-i",
            f"calibration={tmp_path / 'calibration.yaml'}",
            "-o",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    capture = np.load(out / "capture.npz")
    has_3d = np.isfinite(capture["vertices3d"][:, 0, 0])
    assert has_3d[:12].all() and not has_3d[12:17].any() and has_3d[17:].all()
    assert np.nanmean(capture["reprojection_error"][17:]) < 0.3
