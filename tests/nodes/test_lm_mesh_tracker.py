"""LMMeshTracker: zero motion, a known warp, every variant runs, eq. 4 gradient, a turn's parallax."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from nodeflow_capture.capture.lm import LMParams
from nodeflow_capture.capture.mesh_model import MeshModel
from nodeflow_capture.lm_mesh_tracker import LMMeshTracker
from nodeflow_capture.types import Frame

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph


def _warped(frame: Frame, a: np.ndarray) -> Frame:
    img = cv2.warpAffine(frame.bgr, a, frame.bgr.shape[1::-1], flags=cv2.INTER_CUBIC,
                         borderMode=cv2.BORDER_REFLECT)
    return Frame(1, 1 / 30, img)


def _track(params, frame0, mesh, frame1, guess):
    lm = LMMeshTracker("lm", params)
    lm.open()
    v0 = lm.process(0, frame=frame0, mesh=mesh)["vertices"]
    return lm.process(1, frame=frame1, mesh=mesh, guess=guess, prev_frame=frame0, prev_vertices=v0)


def test_zero_motion_gives_zero_displacement(scene):
    frame, mesh = scene
    out = _track(LMParams(), frame, mesh, Frame(1, 1 / 30, frame.bgr.copy()), mesh.vertices)
    assert np.abs(out["vertices"] - mesh.vertices).max() < 1e-3


@pytest.mark.parametrize("data_term", ["per_pixel", "normalised"])
@pytest.mark.parametrize("reference", ["first", "both"])
def test_known_affine_warp_is_tracked_from_a_rough_guess(scene, data_term, reference):
    frame, mesh = scene
    a = np.float32([[1.01, 0.01, 1.6], [-0.008, 0.995, -1.1]])
    frame1 = _warped(frame, a)
    truth = mesh.vertices @ a[:, :2].T + a[:, 2]
    rough = truth + np.random.default_rng(0).normal(0, 0.5, truth.shape).astype(np.float32)
    out = _track(LMParams(data_term=data_term, reference=reference, iterations=10), frame, mesh,
                 frame1, rough)
    err = np.linalg.norm(out["vertices"] - truth, axis=1)
    assert np.median(err) < 0.1 and np.percentile(err, 95) < 0.35
    assert np.median(np.linalg.norm(rough - truth, axis=1)) > 0.5


@pytest.mark.parametrize("variant", [dict(data_term="triangle_sum"), dict(smoothness="eq4"),
                                     dict(reference="previous"), dict(initial_guess="zero"),
                                     dict(initial_guess="previous_velocity"), dict(photometric=False),
                                     dict(min_gradient=1.0), dict(robust=2.0), dict(smoothness="vector")])
def test_every_variant_runs_and_improves_on_the_guess(scene, variant):
    frame, mesh = scene
    a = np.float32([[1, 0, 0.8], [0, 1, 0.4]])
    truth = mesh.vertices + a[:, 2]
    guess = mesh.vertices + np.float32([0.3, 0.1])
    out = _track(LMParams(**variant), frame, mesh, _warped(frame, a), guess)
    err = np.median(np.linalg.norm(out["vertices"] - truth, axis=1))
    start = np.median(np.linalg.norm(guess - truth, axis=1))
    assert err < start


def test_eq4_gradient_matches_finite_differences(scene):
    _, mesh = scene
    model = MeshModel(mesh)
    d = np.random.default_rng(2).normal(0, 0.5, (mesh.n_vertices, 2))
    origin = np.zeros_like(d)
    cost, grad, _ = model.smooth_eq4(d, origin, 0.05)
    e = 1e-6
    for k in (0, 7, 101):
        dd = d.copy().ravel()
        dd[k] += e
        num = (model.smooth_eq4(dd.reshape(-1, 2), origin, 0.05)[0] - cost) / e
        assert abs(num - 2 * grad[k]) < 1e-3 * max(1.0, abs(num))


def test_bilinear_sampling_is_exact_for_many_points():
    from nodeflow_capture.capture.raster import sample_bilinear

    rng = np.random.default_rng(4)
    img = rng.uniform(0, 255, (60, 80, 3)).astype(np.float32)
    xy = rng.uniform([0, 0], [78.9, 58.9], (40000, 2))
    x0, y0 = xy[:, 0].astype(int), xy[:, 1].astype(int)
    fx, fy = (xy[:, 0] - x0)[:, None], (xy[:, 1] - y0)[:, None]
    im = img.astype(np.float64)
    exact = ((im[y0, x0] * (1 - fx) + im[y0, x0 + 1] * fx) * (1 - fy)
             + (im[y0 + 1, x0] * (1 - fx) + im[y0 + 1, x0 + 1] * fx) * fy)
    assert np.abs(sample_bilinear(img, xy) - exact).max() < 0.02


def test_leaving_a_turns_parallax_free_follows_the_nose_of_a_turning_head(tmp_path):
    """The 3D head turn (60 frames): with the depth the tracked motion shows, the visible vertices'
    p95 falls (measured 1.36 -> 1.07 px) and the clip stays tracked."""
    graph = Path(__file__).resolve().parents[2] / "graphs" / "ablations" / "synthetic3d.yaml"
    figures = []
    for share in (0.0, 0.9):
        out = tmp_path / str(share)
        outcome = run_graph(load_graph(graph, {"frames": 60}, [f"capture/lm.parallax={share}"], out), out,
                            progress=False)
        assert outcome.status == "ok", outcome.error
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["frames"] == 60
        figures.append(metrics["visible_vertex_error_px"]["p95"])
    without, with_parallax = figures
    assert with_parallax < 0.9 * without
