"""Targets: default and user 2D / 3D targets load with their markup; the shared 3D face models work."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.mesh_io import write_obj
from nodeflow_capture.retarget.rig import build_rig
from nodeflow_capture.retarget.shell import ShellDeformer
from nodeflow_capture.retarget.similarity import apply
from nodeflow_capture.retarget.targets import load_target2d, load_target3d
from scipy.spatial import Delaunay

MARKUP = load_markup("capture44")


def test_default_targets_carry_the_markup_points():
    cartoon = load_target2d(MARKUP)
    assert cartoon.image.shape == (512, 512, 3) and cartoon.landmarks.shape == (44, 2)
    head = load_target3d(MARKUP, vertices=2000)
    assert head.landmarks.shape == (44, 3) and head.colours is not None


def test_a_user_image_finds_its_landmarks_beside_it(tmp_path):
    image = np.full((300, 300, 3), 200, np.uint8)
    cv2.imwrite(str(tmp_path / "face.png"), image)
    with pytest.raises(InputError, match="no landmarks file"):
        load_target2d(MARKUP, str(tmp_path / "face.png"))
    pts = np.random.default_rng(0).uniform(20, 280, (68, 2))
    (tmp_path / "face.json").write_text(json.dumps({"points": pts.tolist()}))
    target = load_target2d(MARKUP, str(tmp_path / "face.png"))
    np.testing.assert_allclose(target.landmarks, MARKUP.select(pts, np.float64))
    (tmp_path / "big.json").write_text(json.dumps({"points": (pts * 3).tolist()}))
    with pytest.raises(InputError, match="outside the 300x300"):
        load_target2d(MARKUP, str(tmp_path / "face.png"), str(tmp_path / "big.json"))
    with pytest.raises(InputError, match="no such file"):
        load_target2d(MARKUP, str(tmp_path / "none.png"))


@pytest.fixture(scope="module")
def sfm(shared_data):
    return np.load(shared_data / "models3d" / "sfm" / "sfm_3448.npz")


def test_the_surrey_face_model_loads_as_a_target_with_its_landmark_map(tmp_path, sfm):
    write_obj(tmp_path / "sfm.obj", sfm["mean_vertices"], sfm["triangles"])
    (tmp_path / "map.json").write_text(json.dumps(sfm["ibug_vertex"].tolist()))
    target = load_target3d(MARKUP, str(tmp_path / "sfm.obj"), str(tmp_path / "map.json"))
    assert target.vertices.shape == (3448, 3)
    np.testing.assert_allclose(target.landmarks, MARKUP.select(sfm["mean_vertices"][sfm["ibug_vertex"]],
                                                               np.float64), atol=1e-4)


def test_eos_landmark_maps_are_read_and_a_map_without_the_jaw_is_refused(tmp_path, shared_data, sfm):
    folder = shared_data / "models3d" / "sfm"
    with pytest.raises(InputError, match="names vertex 2086, but the mesh has 845 vertices"):
        load_target3d(MARKUP, str(folder / "sfm_reference.obj"), str(folder / "ibug_to_sfm.txt"))
    write_obj(tmp_path / "sfm.obj", sfm["mean_vertices"], sfm["triangles"])
    with pytest.raises(InputError, match=r"no vertex for iBUG landmark\(s\) 1, 2"):
        load_target3d(MARKUP, str(tmp_path / "sfm.obj"), str(folder / "ibug_to_sfm.txt"))


def test_the_mediapipe_canonical_mesh_reads(shared_data):
    from nodeflow_capture.retarget.mesh_io import read_mesh

    folder = shared_data / "models3d" / "mediapipe_canonical"
    vertices, triangles, _ = read_mesh(folder / "canonical_face_model.obj")
    assert vertices.shape == (468, 3) and triangles.max() < 468


@pytest.mark.parametrize("expression", ["happiness", "surprise", "sadness"])
def test_deform3d_rebuilds_a_surrey_expression_from_its_driving_points(sfm, expression):
    """Ground truth: a 3D capture of the SFM's own expression, retargeted onto the SFM mean face."""
    v = sfm["mean_vertices"].astype(np.float64)
    f = sfm["triangles"].astype(np.int64)
    ids = sfm["ibug_vertex"]
    delta = sfm["blendshapes"][list(sfm["blendshape_names"]).index(expression)].astype(np.float64)
    from nodeflow_capture.retarget.targets import Target3D

    target = Target3D(v, f, MARKUP.select(v[ids], np.float64), None, "sfm")
    inner = Delaunay(target.landmarks[:, :2]).find_simplex(v[:, :2]) >= 0
    pick = np.random.default_rng(0).choice(np.flatnonzero(inner), 250, replace=False)
    source = np.vstack([target.landmarks, v[pick]])
    triangles = Delaunay(source[:, :2]).simplices
    rig = build_rig(source, triangles, np.arange(44), MARKUP.stable, target, camera_frame=False)
    frame = np.vstack([MARKUP.select((v + delta)[ids], np.float64), (v + delta)[pick]])
    points, head = rig.transfer(frame)
    deformer = ShellDeformer(v, f, rig.surface)
    result = apply(head, deformer.deform(points - rig.rest))
    error = np.linalg.norm(result - (v + delta), axis=1)[inner]
    size = np.linalg.norm(delta, axis=1)[inner]
    assert np.median(error) < 0.5 and np.percentile(error, 95) < 2.0
    assert np.median(error) < 0.2 * np.median(size)


def test_a_mesh_turned_the_wrong_way_is_refused_saying_how_to_turn_it(tmp_path, sfm):
    vertices = sfm["mean_vertices"].astype(np.float64)
    (tmp_path / "map.json").write_text(json.dumps(sfm["ibug_vertex"].tolist()))
    for name, turned, message in (("back.obj", vertices * [-1, 1, -1], "face \\+z"),
                                  ("upside.obj", vertices * [-1, -1, 1], "y up")):
        write_obj(tmp_path / name, turned, sfm["triangles"])
        with pytest.raises(InputError, match=message):
            load_target3d(MARKUP, str(tmp_path / name), str(tmp_path / "map.json"))
