"""SyntheticStereo: truth agreeing with its pictures, its rig written as calibration, unequal cameras."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.geometry import project
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.synthetic_stereo import SyntheticStereo

from nodeflow.node import RunContext


def _packets(tmp_path, **params):
    source = SyntheticStereo("src", SyntheticStereo.Params(**params), run=RunContext(out_dir=tmp_path))
    source.open()
    source.run.commit()
    return source, [p for _, p in source.packets()]


def test_the_truth_agrees_with_both_views_and_the_rig_is_written(tmp_path):
    source, packets = _packets(tmp_path, frames=6, noise=0.0)
    calibration = StereoCalibration.load(tmp_path / "calibration.yaml")
    assert calibration.baseline_mm == 80.0 and calibration.image_size == (640, 480)
    first = packets[0]
    landmarks = first["first_landmarks"].astype(np.float64)
    truth0 = first["truth"]
    np.testing.assert_allclose(truth0.map(landmarks), landmarks, atol=1e-6)
    later = packets[5]["truth"]
    moved3d = later.map3d(landmarks)
    vertices = source.scene.camera_vertices(5)[source.scene.face.landmark_vertex]
    np.testing.assert_allclose(moved3d, vertices, atol=1e-4)
    np.testing.assert_allclose(
        later.map_right(landmarks),
        project(calibration.K2, vertices @ calibration.R.T + calibration.T),
        atol=1e-4,
    )
    assert 560 < np.median(moved3d[:, 2]) < 640


def test_the_right_camera_is_darker_and_the_views_differ_by_disparity(tmp_path):
    _, packets = _packets(tmp_path, frames=2)
    left, right = packets[0]["frame"].gray, packets[0]["right"].gray
    assert float(right.std()) < 0.95 * float(left.std())
    assert not np.array_equal(left, right)


def test_the_surrey_face_model_can_be_the_face(tmp_path, shared_data):
    model = shared_data / "models3d" / "sfm" / "sfm_3448.npz"
    source, packets = _packets(tmp_path, frames=3, model=str(model))
    assert len(source.scene.face.names) == 6
    assert packets[0]["frame"].gray.std() > 20
    face = packets[0]["truth"].map3d(packets[0]["first_landmarks"].astype(np.float64)[[30, 36, 45]])
    assert np.isfinite(face).all()


def test_the_surrey_face_models_open_mouth_is_closed(tmp_path, shared_data):
    """The SFM has a hole at the mouth; a camera must not see the wall through it."""
    import igl

    source, packets = _packets(
        tmp_path, frames=1, noise=0.0, model=str(shared_data / "models3d" / "sfm" / "sfm_3448.npz")
    )
    face = source.scene.face
    data = np.load(shared_data / "models3d" / "sfm" / "sfm_3448.npz")
    assert len(face.triangles) == len(data["triangles"]) + len(data["mouth_loop"]) - 2
    normals = igl.per_face_normals(face.rest, face.triangles[len(data["triangles"]) :], np.array([0.0, 0, 1]))
    assert (normals[:, 2] > 0).all()
    mouth = packets[0]["first_landmarks"][[62, 66]].mean(axis=0).round().astype(int)
    wall = source.scene.backgrounds[0][mouth[1], mouth[0]]
    seen = packets[0]["frame"].bgr[mouth[1], mouth[0]].astype(np.float64)
    assert np.abs(seen - wall).max() > 5
