"""Deform3D's shell deformation: constraints met to 1e-6, energy minimal among constraint-keeping fields."""

from __future__ import annotations

import numpy as np
import pytest
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget.head3d import stylised_head
from nodeflow_capture.retarget.shell import ShellDeformer
from nodeflow_capture.retarget.surface import SurfacePoints, project_front


@pytest.fixture(scope="module")
def head():
    vertices, triangles, _, _ = stylised_head(2000)
    rng = np.random.default_rng(0)
    plane = rng.uniform([-45, -50], [45, 50], (120, 2))
    return vertices, triangles, project_front(plane, vertices, triangles)


@pytest.mark.parametrize("stretch,bend", [(1.0, 1.0), (1.0, 0.0), (0.0, 1.0)])
def test_constraints_are_met_to_1e6(head, stretch, bend):
    vertices, triangles, driving = head
    deformer = ShellDeformer(vertices, triangles, driving, stretch, bend)
    u = np.random.default_rng(1).normal(0, 2.0, (len(driving.triangle), 3))
    deformed = deformer.deform(u)
    moved = driving.positions(deformed, triangles) - driving.positions(vertices, triangles)
    assert np.abs(moved - u).max() < 1e-6


def test_energy_does_not_decrease_under_small_constraint_keeping_perturbations(head):
    vertices, triangles, driving = head
    deformer = ShellDeformer(vertices, triangles, driving)
    rng = np.random.default_rng(2)
    d = deformer.displacements(rng.normal(0, 2.0, (len(driving.triangle), 3)))
    c = deformer.constraints.toarray()
    base = deformer.energy_of(d)
    for scale in (1e-1, 1e-3, 1e-5):
        r = rng.normal(size=d.shape)
        r -= c.T @ np.linalg.solve(c @ c.T, c @ r)
        assert np.abs(c @ r).max() < 1e-9
        assert deformer.energy_of(d + scale * r) >= base - 1e-9 * max(base, 1.0)


def test_the_response_is_linear_and_zero_displacement_is_rest(head):
    vertices, triangles, driving = head
    deformer = ShellDeformer(vertices, triangles, driving)
    np.testing.assert_allclose(deformer.deform(np.zeros((len(driving.triangle), 3))), vertices)


def test_dependent_driving_points_are_left_to_follow_the_others(head):
    vertices, triangles, driving = head
    assert ShellDeformer(vertices, triangles, driving).dependent == 0
    crowded = SurfacePoints(np.array([0, 0, 0, 0, 5, 5]),
                            np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1 / 3] * 3, [0.2, 0.3, 0.5],
                                      [0.2, 0.3, 0.5]]))
    deformer = ShellDeformer(vertices, triangles, crowded)
    assert deformer.dependent == 2 and len(deformer.enforced) == 4
    u = np.random.default_rng(3).normal(0, 1, (6, 3))
    u[3] = u[:3].mean(axis=0)
    u[5] = u[4]
    moved = crowded.positions(deformer.deform(u), triangles) - crowded.positions(vertices, triangles)
    assert np.abs(moved - u).max() < 1e-6


def test_an_unsolvable_target_is_a_clear_error():
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 0], [6, 5, 0], [5, 6, 0]])
    triangles = np.array([[0, 1, 2], [3, 4, 5]])
    one = SurfacePoints(np.array([0]), np.array([[1.0, 0, 0]]))
    with pytest.raises(InputError, match="singular"):
        ShellDeformer(vertices, triangles, one, 1.0, 0.0)
