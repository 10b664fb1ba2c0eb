"""The depth a tracked mesh's motion shows: a turning relief's shape recovered, other motion refused."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.mesh_model import boundary_vertices
from nodeflow_capture.capture.parallax import MIN_FRAMES, ParallaxDepth

from tests.nodes.capture.test_folds import MESH

V = MESH.vertices.astype(np.float64)
NOSE = MESH.feature_index[27:36]


def _estimate() -> ParallaxDepth:
    return ParallaxDepth(V, NOSE, boundary_vertices(MESH.triangles))


def _non_affine(z: np.ndarray) -> np.ndarray:
    layout = np.c_[V, np.ones(len(V))]
    return z - layout @ np.linalg.lstsq(layout, z, rcond=None)[0]


def _frames(z: np.ndarray | None, warp: np.ndarray | None = None, n: int = 20) -> list[np.ndarray]:
    """Positions of a head turning (angle up to 0.3 rad: affine + z w) or of a warp growing, with noise."""
    rng = np.random.default_rng(1)
    out = []
    for t in range(1, n + 1):
        angle = 0.3 * np.sin(t / 6.0)
        c, s = np.cos(0.1 * angle), np.sin(0.1 * angle)
        x = (V - V.mean(axis=0)) @ np.array([[c, -s], [s, c]]).T * (1 + 0.02 * angle) + V.mean(axis=0) + t
        if z is not None:
            x += np.outer(z, [angle, 0.3 * angle])
        if warp is not None:
            x += warp * t / n
        out.append(x + rng.normal(scale=0.05, size=x.shape))
    return out


def test_a_turning_reliefs_depth_is_recovered_after_a_few_frames():
    nose = V[MESH.feature_index[30]]
    z = 25.0 * np.exp(-0.5 * np.sum((V - nose) ** 2, axis=1) / 12.0**2) \
        - 0.003 * np.sum((V - V.mean(axis=0)) ** 2, axis=1)
    estimate = _estimate()
    depths = [estimate.add(x) for x in _frames(z)]
    assert all(d is None for d in depths[:MIN_FRAMES - 1]), "not before MIN_FRAMES"
    assert depths[-1] is not None
    truth = _non_affine(z)
    assert abs(depths[-1] @ truth) / np.linalg.norm(truth) > 0.99


def test_rigid_motion_and_a_warp_without_a_nose_give_no_depth():
    still = _estimate()
    assert all(still.add(x) is None for x in _frames(None)), "affine motion: no parallax"
    cheek = V[MESH.feature_index[3]]
    bulge = np.exp(-0.5 * np.sum((V - cheek) ** 2, axis=1) / 20.0**2)
    warp = np.c_[6.0 * bulge, 2.0 * bulge]
    warped = _estimate()
    assert all(warped.add(x) is None for x in _frames(None, warp)), "a cheek's bulge is not a head's relief"


def test_the_scatter_is_the_sum_of_the_non_affine_motions_outer_products():
    estimate = _estimate()
    frames = _frames(np.linspace(0.0, 5.0, len(V)))
    for x in frames:
        estimate.add(x)
    motions = [_non_affine(x - V) for x in frames]
    scatter = sum(r @ r.T for r in motions)
    assert np.allclose(np.triu(estimate.scatter), np.triu(scatter), atol=1e-9 * np.abs(scatter).max())
    assert np.isclose(np.trace(estimate.scatter), np.trace(scatter))  # the total motion the share is of
