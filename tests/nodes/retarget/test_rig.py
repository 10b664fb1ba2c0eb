"""Retargeting: identity retargeting reproduces the capture, head motion apart from expression, 3D lifting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget import similarity
from nodeflow_capture.retarget.rig import build_rig
from nodeflow_capture.retarget.targets import Target2D, load_target2d, load_target3d

ASTRONAUT = Path(__file__).resolve().parents[3] / "nodes" / "data" / "astronaut_68.json"
MARKUP = load_markup("capture44")


@pytest.fixture(scope="module")
def source():
    points = MARKUP.select(read_landmarks(ASTRONAUT))
    return build_mesh(points, MARKUP, 300)


def _expression(mesh, amount: float = 1.0) -> np.ndarray:
    """A smooth non-rigid motion of the mesh: the lower face opens, the brows rise."""
    v = mesh.vertices.astype(np.float64)
    centre = v.mean(axis=0)
    below = np.clip((v[:, 1] - centre[1]) / 60.0, 0, None)
    above = np.clip((centre[1] - v[:, 1]) / 60.0, 0, None)
    return np.column_stack([0.5 * np.sin(v[:, 0] / 30.0), 6.0 * below**2 - 3.0 * above]) * amount


def _rig(mesh, target, **kw):
    return build_rig(mesh.vertices, mesh.triangles, mesh.feature_index, MARKUP.stable, target, **kw)


@pytest.mark.parametrize("head_mode", ["separate", "raw"])
@pytest.mark.parametrize("correspondence", ["features", "vertices"])
def test_identity_retargeting_reproduces_the_capture(source, head_mode, correspondence):
    features = source.vertices[source.feature_index].astype(float)
    itself = Target2D(np.zeros((512, 512, 3), np.uint8), features, "self")
    rig = _rig(source, itself, head_mode=head_mode, correspondence=correspondence)
    np.testing.assert_allclose(rig.rest, source.vertices, atol=1e-6)
    assert rig.scale == pytest.approx(1.0, abs=1e-9)
    turn = similarity.fit_similarity(np.eye(2), np.eye(2))
    turn[:2, :2] = 1.05 * np.array([[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]])
    turn[:2, 2] = [12.0, -5.0]
    for frame in (source.vertices + _expression(source),
                  similarity.apply(turn, source.vertices + _expression(source, 0.5))):
        points, head = rig.transfer(frame)
        np.testing.assert_allclose(similarity.apply(head, points), frame, atol=1e-6)


def test_a_head_turn_moves_the_target_rigidly_and_leaves_the_expression_alone(source):
    rig = _rig(source, load_target2d(MARKUP))
    expressive = source.vertices + _expression(source)
    still, still_head = rig.transfer(expressive)
    turn = np.eye(3)
    turn[:2, :2] = 0.9 * np.array([[np.cos(0.25), -np.sin(0.25)], [np.sin(0.25), np.cos(0.25)]])
    turn[:2, 2] = [30.0, 10.0]
    turned, head = rig.transfer(similarity.apply(turn, expressive))
    np.testing.assert_allclose(turned, still, atol=1e-6)
    np.testing.assert_allclose(head[:2, :2], turn[:2, :2] @ still_head[:2, :2], atol=1e-9)
    raw = _rig(source, load_target2d(MARKUP), head_mode="raw")
    smeared, _ = raw.transfer(similarity.apply(turn, expressive))
    assert np.abs(smeared - still).max() > 10.0


def test_displacements_are_scaled_by_the_edge_length_ratio(source):
    features = source.vertices[source.feature_index]
    big = Target2D(np.zeros((900, 900, 3), np.uint8), 2.0 * features + 40.0, "big")
    rig = _rig(source, big, head_mode="raw")
    assert rig.scale == pytest.approx(2.0, rel=1e-6)
    d = _expression(source)
    points, _ = rig.transfer(source.vertices + d)
    np.testing.assert_allclose(points - rig.rest, 2.0 * d, atol=1e-9)
    local = _rig(source, big, head_mode="raw", displacement="local")
    np.testing.assert_allclose(local.transfer(source.vertices + d)[0] - local.rest, 2.0 * d, atol=1e-5)


def test_a_monocular_capture_drives_a_3d_target_along_its_surface(source):
    target = load_target3d(MARKUP, vertices=3000)
    rig = _rig(source, target)
    assert rig.lift and rig.rest.shape == (source.n_vertices, 3)
    on_surface = rig.surface.positions(target.vertices, target.triangles)
    np.testing.assert_allclose(rig.rest, on_surface)
    feature_xy = rig.rest[source.feature_index, :2]
    np.testing.assert_allclose(feature_xy, target.landmarks[:, :2], atol=1e-6)
    points, head = rig.transfer(source.vertices + _expression(source))
    moved = points - rig.rest
    normal_part = np.abs(np.sum(moved * rig.normals, axis=1))
    steep = np.abs(rig.normals[:, 2]) >= 0.2
    assert normal_part[steep].max() < 1e-9
    assert np.abs(moved[:, 1]).max() > 1.0
    assert head.shape == (4, 4)


def test_a_markup_mismatch_is_a_clear_error(source):
    wrong = Target2D(np.zeros((10, 10, 3), np.uint8), np.zeros((10, 2)), "ten")
    with pytest.raises(InputError, match="10 landmarks"):
        _rig(source, wrong)


def test_a_3d_capture_retargets_onto_itself_with_either_correspondence():
    target = load_target3d(MARKUP, vertices=2000)
    rng = np.random.default_rng(4)
    free = np.setdiff1d(np.arange(len(target.vertices)), np.arange(68))
    inner = free[np.abs(target.vertices[free, 0]) < 40][:150]
    source = np.vstack([target.landmarks, target.vertices[inner]])
    from scipy.spatial import Delaunay as Triangulation

    triangles = Triangulation(source[:, :2]).simplices
    moved = source + rng.normal(0, 0.3, source.shape)
    for correspondence in ("features", "vertices"):
        rig = build_rig(source, triangles, np.arange(44), MARKUP.stable, target,
                        correspondence=correspondence, head_mode="raw", camera_frame=False)
        assert rig.rest.shape == source.shape and np.isfinite(rig.rest).all()
        points, _ = rig.transfer(moved)
        np.testing.assert_allclose(points - rig.rest, rig.scale * (moved - source), atol=1e-9)


def test_pose3d_keeps_head_turns_out_of_the_expression():
    """A 3D head turning up to 15° with no expression: the cartoon should not move but as a whole."""
    from nodeflow_capture.face_images import load_face
    from nodeflow_capture.geometry import project
    from nodeflow_capture.stereo.render import rasterise
    from nodeflow_capture.stereo.synthetic import (
        StereoMotion,
        StereoScene,
        StereoTruth,
        default_face,
        rig_calibration,
    )

    photo, photo_landmarks = load_face("astronaut", None)
    face = default_face(photo, photo_landmarks, vertices=3000)
    calibration = rig_calibration(640, 480, 800, 80)
    scene = StereoScene(face, StereoMotion(40, expression=0.0, head_deg=15, head_mm=5), calibration)
    fragments = rasterise(calibration.K1, scene.camera_vertices(0), face.triangles, (640, 480))
    marks = project(calibration.K1, scene.camera_vertices(0)[face.landmark_vertex])
    mesh = build_mesh(MARKUP.select(marks), MARKUP, 300)
    cartoon = load_target2d(MARKUP)
    leak = {}
    for mode in ("separate", "pose3d"):
        rig = build_rig(mesh.vertices, mesh.triangles, mesh.feature_index, MARKUP.stable, cartoon,
                        head_mode=mode, image_size=(640, 480), focal=800.0)
        moved = [rig.transfer(StereoTruth(scene, fragments, t).map(mesh.vertices))[0] - rig.rest
                 for t in range(0, 40, 4)]
        leak[mode] = np.median(np.linalg.norm(np.concatenate(moved), axis=1))
    assert leak["pose3d"] < 0.3 * leak["separate"]
    with pytest.raises(InputError, match="needs the frames"):
        _rig(mesh, cartoon, head_mode="pose3d")
