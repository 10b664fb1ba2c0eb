"""Finding what a run folder holds; clear messages for missing, incomplete or inconsistent folders."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_viewer.run_data import load_run


def test_the_demo_run_is_found_whole(demo_run):
    run = load_run(demo_run)
    try:
        assert run.frames == 8 and run.valid.all()
        assert run.capture["vertices"].shape[0] == 8 and run.target3d["vertices"].shape[0] == 8
        assert run.source is not None and run.source_note == "source.mp4" and run.cartoon is not None
        scalars = run.capture_scalars
        assert set(scalars) == {"error", "displacement", "confidence", "visibility"}
        assert np.all(scalars["displacement"][0] == 0)
        first = run.source[0]
        assert first is not None and first.shape[:2][::-1] == run.source.size
        assert run.source[5] is not None and run.source[2] is not None
    finally:
        run.close()


def test_missing_and_empty_folders_are_named(tmp_path):
    with pytest.raises(InputError, match="no such run folder"):
        load_run(tmp_path / "nothing")
    with pytest.raises(InputError, match=r"none of capture\.npz.*did not finish"):
        load_run(tmp_path)


def test_a_truncated_file_and_disagreeing_files_are_refused(demo_run, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(demo_run, broken)
    (broken / "capture.npz").write_bytes((demo_run / "capture.npz").read_bytes()[:500])
    with pytest.raises(InputError, match=r"capture\.npz: cannot read it"):
        load_run(broken)
    other = tmp_path / "other"
    shutil.copytree(demo_run, other)
    with np.load(demo_run / "target3d.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["valid"] = arrays["valid"][:5]
    np.savez(other / "target3d.npz", **arrays)
    with pytest.raises(InputError, match="disagree on the number of frames"):
        load_run(other)


def test_without_source_mp4_the_overlay_is_used_and_said(demo_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(demo_run, copy)
    (copy / "source.mp4").unlink()
    run = load_run(copy)
    try:
        assert "overlay.mp4" in run.source_note
    finally:
        run.close()
