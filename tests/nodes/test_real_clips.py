"""The capture on the shared real clips: all valid, loss at a cut, no face at all."""

from __future__ import annotations

import json

import numpy as np

from nodeflow.cli import main
from tests.nodes.test_graphs import GRAPHS


def _capture(shared_data, clip, out):
    code = main(["run", str(GRAPHS / "capture2d.yaml"), "-i", f"video={shared_data / 'video' / clip}",
                 "-o", str(out), "--no-progress"])
    return code, out


def test_single_face_every_frame_valid_and_jitter_reported(shared_data, tmp_path, capsys):
    code, out = _capture(shared_data, "single_face.mp4", tmp_path)
    assert code == 0
    cap = np.load(out / "capture.npz")
    assert cap["valid"].all() and len(cap["valid"]) == 72
    assert np.isfinite(cap["vertices"]).all()
    metrics = json.loads((out / "metrics.json").read_text())
    assert 0 < metrics["jitter_px"] < 2.0
    assert "jitter" in capsys.readouterr().out


def test_face_then_cut_is_declared_lost_and_nothing_is_invented(shared_data, tmp_path):
    code, out = _capture(shared_data, "face_noface.mov", tmp_path)
    assert code == 0
    valid = np.load(out / "capture.npz")["valid"]
    cut = 72
    assert valid[:cut].all()
    assert not valid[cut + 3:].any(), "no valid mesh on face-less frames"
    assert np.flatnonzero(~valid)[0] <= cut + 3
    assert np.isnan(np.load(out / "capture.npz")["vertices"][cut + 3:]).all()


def test_clip_without_a_face_ends_with_a_message_and_exit_code_4(shared_data, tmp_path, capsys):
    code, out = _capture(shared_data, "no_face.mp4", tmp_path)
    assert code == 4
    err = capsys.readouterr().err
    assert "no face was found" in err and "Traceback" not in err
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"
