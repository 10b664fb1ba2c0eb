"""Accuracy of the monocular capture against exact ground truth (SyntheticFace, 120 frames,
640x480, face 250 px, true first-frame points), and the paper's claims measured."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph

GRAPH = Path(__file__).resolve().parents[2] / "graphs" / "ablations" / "synthetic.yaml"


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """Run the synthetic clip through a capture core once per (core, inputs); metrics.json."""
    done: dict = {}

    def run(core: str = "../capture_core.yaml", **inputs) -> dict:
        key = (core, tuple(sorted(inputs.items())))
        if key not in done:
            out = tmp_path_factory.mktemp("accuracy")
            graph = load_graph(GRAPH, {"core": core, **inputs}, None, out)
            outcome = run_graph(graph, out, progress=False)
            assert outcome.status == "ok", outcome.error
            done[key] = json.loads((out / "metrics.json").read_text())
        return done[key]

    return run


@pytest.mark.parametrize("fast_mouth", [False, True])
def test_full_tracker_meets_the_accuracy_targets(capture, fast_mouth):
    m = capture(fast_mouth=fast_mouth)
    assert m["frames"] == 120
    assert m["vertex_error_px"]["median"] <= 0.3
    assert m["vertex_error_px"]["p95"] <= 1.0
    assert m["feature_error_px"]["median"] <= 0.5
    assert m["last_vs_frame10"] <= 1.5


def test_mesh_tracking_beats_laplacian_interpolation_away_from_feature_points(capture):
    full = capture()["far_vertex_error_px"]
    interpolated = capture("core_lk_pf_laplacian.yaml")["far_vertex_error_px"]
    assert full["median"] < interpolated["median"] and full["p95"] < interpolated["p95"]


def test_particle_filter_beats_lk_alone_on_a_fast_mouth(capture):
    with_pf = capture("core_lk_pf_laplacian.yaml", fast_mouth=True)["feature_error_px"]
    lk_only = capture("core_lk_laplacian.yaml", fast_mouth=True)["feature_error_px"]
    assert with_pf["median"] < lk_only["median"] and with_pf["p95"] < lk_only["p95"]


def test_full_tracker_beats_plain_lk_on_every_vertex(capture):
    full, baseline = capture(), capture("core_lk_vertices.yaml")
    for key in ("median", "p95"):
        assert full["vertex_error_px"][key] < baseline["vertex_error_px"][key]
    assert full["late_error_px"] < 0.25 * baseline["late_error_px"]
