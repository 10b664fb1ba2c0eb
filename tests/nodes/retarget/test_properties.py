"""Property tests of the retargeting invariants: exact interpolation, identity retargeting, zero motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.rbf import MultiquadricRBF
from nodeflow_capture.retarget.rig import build_rig
from nodeflow_capture.retarget.similarity import apply, fit_similarity
from nodeflow_capture.retarget.targets import Target2D, load_target2d

MARKUP = load_markup("capture44")
ASTRONAUT = Path(__file__).resolve().parents[3] / "nodes" / "data" / "astronaut_68.json"
SOURCE = build_mesh(MARKUP.select(read_landmarks(ASTRONAUT)), MARKUP, 200)
CARTOON = load_target2d(MARKUP)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(5, 60), dim=st.sampled_from([2, 3]), affine=st.booleans())
def test_the_rbf_interpolates_its_centres(seed, n, dim, affine):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-100, 100, (n, dim))
    centres += rng.uniform(0, 1e-3, centres.shape) * np.arange(n)[:, None]
    values = rng.normal(0, 50, (n, 2))
    rbf = MultiquadricRBF.fit(centres, values, affine)
    assert np.abs(rbf(centres) - values).max() <= 1e-7 * max(1.0, np.abs(values).max())


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    amount=st.floats(0.0, 4.0),
    angle=st.floats(-0.3, 0.3),
    head=st.sampled_from(["separate", "raw", "ignore"]),
)
def test_identity_retargeting_returns_the_capture(seed, amount, angle, head):
    rng = np.random.default_rng(seed)
    itself = Target2D(CARTOON.image, SOURCE.vertices[SOURCE.feature_index].astype(np.float64), "self")
    rig = build_rig(
        SOURCE.vertices, SOURCE.triangles, SOURCE.feature_index, MARKUP.stable, itself, head_mode=head
    )
    turn = np.eye(3)
    turn[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    turn[:2, 2] = rng.uniform(-20, 20, 2)
    frame = apply(turn, SOURCE.vertices + rng.normal(0, amount, SOURCE.vertices.shape))
    points, motion = rig.transfer(frame)
    if head == "ignore":
        np.testing.assert_allclose(motion, np.eye(3))
        motion = fit_similarity(SOURCE.vertices[rig.stable], frame[rig.stable])
    np.testing.assert_allclose(apply(motion, points), frame, atol=1e-6)


@settings(max_examples=10, deadline=None)
@given(
    head=st.sampled_from(["separate", "raw", "ignore"]), displacement=st.sampled_from(["edge_ratio", "local"])
)
def test_zero_motion_gives_zero_displacement(head, displacement):
    rig = build_rig(
        SOURCE.vertices,
        SOURCE.triangles,
        SOURCE.feature_index,
        MARKUP.stable,
        CARTOON,
        head_mode=head,
        displacement=displacement,
    )
    points, motion = rig.transfer(SOURCE.vertices)
    np.testing.assert_allclose(points, rig.rest, atol=1e-9)
    np.testing.assert_allclose(motion, np.eye(3), atol=1e-9)
