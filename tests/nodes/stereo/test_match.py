"""Epipolar matching in the right view: sub-pixel, blind to gain differences, sound at the face border."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.face_images import load_face
from nodeflow_capture.geometry import project
from nodeflow_capture.markup import load_markup
from nodeflow_capture.stereo.match import Rectifier, match_points
from nodeflow_capture.stereo.synthetic import (
    StereoMotion,
    StereoScene,
    StereoTruth,
    default_face,
    rig_calibration,
)

MARKUP = load_markup("capture44")


@pytest.fixture(scope="module")
def pair():
    photo, landmarks = load_face("astronaut", None)
    face = default_face(photo, landmarks)
    calibration = rig_calibration(640, 480, 800, 80)
    scene = StereoScene(face, StereoMotion(10), calibration)
    left, right, fragments = scene.render(0)
    marks = project(calibration.K1, scene.camera_vertices(0)[face.landmark_vertex])
    mesh = build_mesh(MARKUP.select(marks), MARKUP, 300)
    truth = StereoTruth(scene, fragments, 0).map_right(mesh.vertices)
    return left, right, mesh, calibration, truth


def _gray(image: np.ndarray, gain: float, offset: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = image * gain + offset + rng.normal(0, 1.0, image.shape)
    return cv2.cvtColor(np.clip(out, 0, 255).astype(np.uint8), cv2.COLOR_BGR2GRAY)


@pytest.mark.parametrize("gain,offset", [(1.0, 0.0), (0.7, 25.0)])
def test_matches_are_sub_pixel_whatever_the_right_camera_gain(pair, gain, offset):
    left, right, mesh, calibration, truth = pair
    result = match_points(
        _gray(left, 1.0, 0.0, 0), _gray(right, gain, offset, 1), mesh.vertices, mesh.triangles, calibration
    )
    error = np.linalg.norm(result.points - truth, axis=1)
    assert np.median(error) < 0.1 and np.percentile(error, 95) < 0.5 and error.max() < 1.5
    border = np.r_[mesh.feature_index[list(MARKUP.outline)], mesh.seam_index]
    assert np.percentile(error[border], 95) < 1.0
    assert np.median(result.score) > 0.9


def test_rectification_round_trips_points():
    calibration = rig_calibration(640, 480, 800, 80)
    rect = Rectifier(calibration)
    points = np.random.default_rng(0).uniform([50, 50], [590, 430], (20, 2))
    for view in (0, 1):
        np.testing.assert_allclose(
            rect.from_rectified(rect.to_rectified(points, view), view), points, atol=1e-6
        )


def test_the_node_matches_again_when_a_new_left_mesh_arrives(pair):
    from dataclasses import replace

    from nodeflow_capture.stereo_match import StereoMatch
    from nodeflow_capture.types import Frame

    left, right, mesh, calibration, _ = pair
    node = StereoMatch("match", StereoMatch.Params())
    node.open()
    frames = (
        Frame(0, 0.0, np.clip(left, 0, 255).astype(np.uint8)),
        Frame(0, 0.0, np.clip(right, 0, 255).astype(np.uint8)),
    )
    first = node.process(0, *frames, mesh, calibration)
    assert first is not None and first["right_mesh"].vertices.shape == mesh.vertices.shape
    assert node.process(1, *frames, mesh, calibration) is None
    again = node.process(2, *frames, replace(mesh, vertices=mesh.vertices + 0.5), calibration)
    assert again is not None
