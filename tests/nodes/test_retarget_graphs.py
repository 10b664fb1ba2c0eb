"""The retargeting graphs end to end: side-by-side, cartoon and 3D exports, real clips, bad targets."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.render2d import Render2D
from nodeflow_capture.retarget.gltf import read_morph_animation
from nodeflow_capture.retarget.rig import build_rig
from nodeflow_capture.retarget.targets import load_target2d
from nodeflow_capture.types import Frame

from nodeflow.cli import main
from nodeflow.graph import load_graph
from nodeflow.node import RunContext
from nodeflow.runs import run_graph

GRAPHS = Path(__file__).resolve().parents[2] / "graphs"
ASTRONAUT = Path(__file__).resolve().parents[2] / "nodes" / "data" / "astronaut_68.json"


def _frames(path: Path) -> int:
    return int(cv2.VideoCapture(str(path)).get(cv2.CAP_PROP_FRAME_COUNT))


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    graph = load_graph(GRAPHS / "demo.yaml", inputs={"frames": 12}, overrides=["show.sheet_frames=[0,6,11]"],
                       out_dir=out)
    outcome = run_graph(graph, out, progress=False)
    assert outcome.status == "ok", outcome.error
    return out


def test_the_demo_writes_the_side_by_side_video_and_contact_sheet(demo):
    assert _frames(demo / "side_by_side.mp4") == 12 and _frames(demo / "cartoon.mp4") == 12
    side = cv2.VideoCapture(str(demo / "side_by_side.mp4"))
    ok, first = side.read()
    assert ok and first.shape[1] > 2 * first.shape[0]
    sheet = cv2.imread(str(demo / "contact_sheet.png"))
    assert sheet.shape[0] == 3 * (first.shape[0] // 2)


def test_the_demo_animates_the_cartoon_and_the_3d_target(demo):
    cartoon = cv2.VideoCapture(str(demo / "cartoon.mp4"))
    images = [cartoon.read()[1].astype(np.int16) for _ in range(12)]
    assert np.abs(images[11] - images[0]).max() > 40
    arrays = np.load(demo / "target3d.npz")
    assert arrays["valid"].all() and arrays["vertices"].shape == (12, *arrays["rest"].shape)
    motion = np.linalg.norm(arrays["vertices"][11] - arrays["vertices"][0], axis=1)
    assert motion.max() > 0.3  # the first frames move it little: 0.50 (0.59 with a fixed smoothness weight)
    assert len(list((demo / "target3d").glob("frame_*.ply"))) == 12


def test_the_gltf_export_holds_the_deformed_vertices(demo):
    rest, triangles, frames = read_morph_animation(demo / "target3d.glb")
    arrays = np.load(demo / "target3d.npz")
    np.testing.assert_allclose(rest, arrays["rest"], atol=1e-4)
    np.testing.assert_array_equal(triangles, arrays["triangles"])
    np.testing.assert_allclose(frames, arrays["vertices"], atol=1e-4)


def test_the_displacements_csv_has_a_row_per_frame(demo):
    rows = list(csv.reader((demo / "displacements.csv").open()))
    assert len(rows) == 13 and rows[0][:4] == ["frame", "time_s", "valid", "head_angle_deg"]
    assert rows[0][-1] == "dy43" and all(r[2] == "1" for r in rows[1:])
    retarget = np.load(demo / "retarget.npz")
    assert retarget["points"].shape == (12, *retarget["rest"].shape)


def test_render2d_with_zero_displacement_returns_the_target_image(tmp_path):
    markup = load_markup("capture44")
    mesh = build_mesh(markup.select(read_landmarks(ASTRONAUT)), markup, 300)
    target = load_target2d(markup)
    rig = build_rig(mesh.vertices, mesh.triangles, mesh.feature_index, markup.stable, target)
    node = Render2D("render", Render2D.Params(video=None, frames_dir="png"), run=RunContext(out_dir=tmp_path))
    node.open()
    frame = Frame(0, 0.0, np.zeros((64, 64, 3), np.uint8))
    image = node.process(0, frame, target, rig, rig.rest.copy(), np.eye(3))["image"]
    node.close()
    node.run.commit()
    assert np.abs(image.astype(int) - target.image.astype(int)).max() <= 1
    written = cv2.imread(str(tmp_path / "png" / "frame_00000.png"))
    assert np.abs(written.astype(int) - target.image.astype(int)).max() <= 1


def test_a_lost_face_leaves_the_targets_at_rest_and_marks_the_frames_invalid(tmp_path):
    graph = load_graph(GRAPHS / "demo.yaml", inputs={"frames": 30}, out_dir=tmp_path,
                       overrides=["src.cut_at=18", "show.video=null", "mesh_out.sequence=null"])
    outcome = run_graph(graph, tmp_path, progress=False)
    assert outcome.status == "ok", outcome.error
    valid = np.load(tmp_path / "capture.npz")["valid"]
    retarget = np.load(tmp_path / "retarget.npz")
    np.testing.assert_array_equal(retarget["valid"], valid)
    assert np.isnan(retarget["points"][~valid]).all()
    target3d = np.load(tmp_path / "target3d.npz")
    np.testing.assert_array_equal(target3d["valid"], valid)
    assert any("frames without a face show the rest pose" in line for line in outcome.report)
    rows = np.loadtxt(tmp_path / "capture.csv", delimiter=",", skiprows=1)
    assert rows.shape == (30, 4 + 88)
    np.testing.assert_array_equal(rows[:, 2].astype(bool), valid)
    assert np.isnan(rows[~valid, 4:]).all() and (rows[~valid, 3] == 0).all()
    assert np.isfinite(rows[valid, 4:]).all() and (rows[valid, 3] > 0).all()


def test_a_missing_target_file_is_a_clear_error_before_any_frame(tmp_path, capsys):
    code = main(["run", str(GRAPHS / "retarget2d.yaml"), "-i", "video=clip.mp4", "-i",
                 f"target={tmp_path / 'nobody.png'}", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code != 0 and "nobody.png" in err and "Traceback" not in err


def test_retarget2d_on_a_real_clip(shared_data, tmp_path):
    clip = shared_data / "video" / "single_face.mp4"
    code = main(["run", str(GRAPHS / "retarget2d.yaml"), "-i", f"video={clip}",
                 "-s", "src.max_frames=20", "-o", str(tmp_path), "--no-progress"])
    assert code == 0
    assert _frames(tmp_path / "cartoon.mp4") == 20
    retarget = np.load(tmp_path / "retarget.npz")
    assert retarget["valid"].all() and np.isfinite(retarget["points"]).all()


def test_retarget3d_on_a_real_clip_with_the_surrey_face_model(shared_data, tmp_path):
    from nodeflow_capture.retarget.mesh_io import write_obj

    sfm = np.load(shared_data / "models3d" / "sfm" / "sfm_3448.npz")
    write_obj(tmp_path / "sfm.obj", sfm["mean_vertices"], sfm["triangles"])
    (tmp_path / "sfm_map.json").write_text(json.dumps(sfm["ibug_vertex"].tolist()))
    out = tmp_path / "out"
    clip = shared_data / "video" / "single_face.mp4"
    code = main(["run", str(GRAPHS / "retarget3d.yaml"), "-i", f"video={clip}",
                 "-i", f"target={tmp_path / 'sfm.obj'}",
                 "-i", f"target_landmarks={tmp_path / 'sfm_map.json'}",
                 "-s", "src.max_frames=10", "-o", str(out), "--no-progress"])
    assert code == 0
    arrays = np.load(out / "target3d.npz")
    assert arrays["vertices"].shape == (10, 3448, 3) and arrays["valid"].all()
    assert len(list((out / "target3d").glob("*.ply"))) == 10
    assert (out / "target3d.glb").stat().st_size > 10 * 3448 * 12
