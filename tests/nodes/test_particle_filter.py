"""ParticleFilter: stable under zero motion, rejects an LK jump, resampling, determinism."""

from __future__ import annotations

import numpy as np
from nodeflow_capture.capture.particles import PFParams, systematic_resample
from nodeflow_capture.markup import load_markup
from nodeflow_capture.particle_filter import ParticleFilter
from nodeflow_capture.synthetic_face import SyntheticFace


def _clip(n):
    src = SyntheticFace("s", SyntheticFace.Params(frames=n, expression=0, head=0, brightness=0))
    src.open()
    packets = [out for _, out in src.packets()]
    pts = load_markup("capture44").select(packets[0]["landmarks"])
    return [p["frame"] for p in packets], pts


def test_zero_motion_keeps_points_and_a_jump_is_rejected():
    frames, pts = _clip(12)
    pf = ParticleFilter("pf", PFParams(seed=3))
    pf.open()
    state = pf.process(0, frame=frames[0], measurement=pts, init=pts)["state_out"]
    errors = []
    for t in range(1, 12):
        z = pts.copy()
        conf = np.ones(44, np.float32)
        if t == 6:
            z[40] += [6.0, 0.0]
            conf[40] = 0.05
        out = pf.process(t, frame=frames[t], measurement=z, confidence=conf, state=state)
        state = out["state_out"]
        errors.append(np.linalg.norm(out["points"] - pts, axis=1))
    errors = np.array(errors)
    assert np.median(errors) < 0.3
    assert errors[5, 40] < 1.5, "the low-confidence jump must not be followed"


def test_systematic_resampling_keeps_heavy_particles():
    rng = np.random.default_rng(0)
    w = np.zeros((3, 8))
    w[0, 2] = 1.0
    w[1] = 1 / 8
    w[2, [1, 5]] = 0.5
    idx = systematic_resample(w, rng)
    assert (idx[0] == 2).all()
    assert sorted(idx[1]) == list(range(8))
    assert set(idx[2]) == {1, 5} and (idx[2] == 1).sum() == 4


def test_same_seed_same_result():
    frames, pts = _clip(3)
    results = []
    for _ in range(2):
        pf = ParticleFilter("pf", PFParams(seed=7))
        pf.open()
        state = pf.process(0, frame=frames[0], measurement=pts, init=pts)["state_out"]
        results.append(pf.process(1, frame=frames[1], measurement=pts + 0.5, state=state)["points"])
    np.testing.assert_array_equal(*results)
