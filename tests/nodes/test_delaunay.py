"""Delaunay: feature points are vertices, triangles are uniform and of good quality."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.capture.meshing import MeshingError, build_mesh, polygon_area
from nodeflow_capture.face_images import ASTRONAUT_LANDMARKS, load_face, place_face
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.markup import load_markup


@pytest.fixture(scope="module")
def points():
    bgr, lm = load_face("astronaut", None)
    _, lm = place_face(bgr, lm, 640, 480, 250)
    return load_markup("capture44").select(lm)


def _angles(mesh):
    v = mesh.vertices.astype(np.float64)[mesh.triangles]
    out = []
    for k in range(3):
        a, b, c = v[:, k], v[:, (k + 1) % 3], v[:, (k + 2) % 3]
        u, w = b - a, c - a
        cos = (u * w).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(w, axis=1)
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, 1)


def test_mesh_has_feature_points_as_vertices_and_target_density(points):
    markup = load_markup("capture44")
    mesh = build_mesh(points, markup, target_vertices=300)
    np.testing.assert_array_equal(mesh.vertices[mesh.feature_index], points)
    assert 270 <= mesh.n_vertices <= 330
    assert _angles(mesh).min() >= 29.9
    areas = signed_areas(mesh.vertices, mesh.triangles)
    assert (areas > 0).all()
    assert np.percentile(areas, 90) / np.percentile(areas, 10) < 4.0
    region = polygon_area(points[list(markup.outline)].astype(np.float64))
    assert abs(areas.sum() - region) / region < 1e-6


def test_mouth_hole_removes_the_mouth_interior(points):
    markup = load_markup("capture44")
    full = build_mesh(points, markup, 300)
    holed = build_mesh(points, markup, 300, holes=("mouth",))
    centres = holed.vertices[holed.triangles].mean(axis=1)
    mouth = points[list(markup.holes["mouth"])]
    from matplotlib.path import Path

    assert not Path(mouth).contains_points(centres).any()
    assert Path(mouth).contains_points(full.vertices[full.triangles].mean(axis=1)).any()


def test_bad_points_are_refused(points):
    markup = load_markup("capture44")
    with pytest.raises(MeshingError, match="44 finite points"):
        build_mesh(points[:10], markup)
    bad = points.copy()
    bad[3] = np.nan
    with pytest.raises(MeshingError, match="finite"):
        build_mesh(bad, markup)
    with pytest.raises(MeshingError, match="no hole 'nose'"):
        build_mesh(points, markup, holes=("nose",))
    assert ASTRONAUT_LANDMARKS.is_file()
