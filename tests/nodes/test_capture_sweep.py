"""The shipped sweeps (capture, stereo): every variant on every clip is a valid graph."""

from __future__ import annotations

from nodeflow.graph import load_graph
from nodeflow.sweep import load_sweep
from tests.nodes.test_graphs import GRAPHS


def test_every_variant_of_the_capture_sweep_compiles(tmp_path):
    sweep = load_sweep(GRAPHS / "ablations" / "capture_sweep.yaml")
    variants = sweep.variants()
    assert "full: LK + PF + Laplacian + LM + anchor (defaults)" in variants
    assert "no landmark anchor in the tracking (pure tracking; the monitor still checks the landmark fit)" \
        in variants
    assert "no landmark fit at all (pure tracking, unchecked)" in variants
    assert "LM reference: keyframes" in variants
    assert "LM capture/lm.lam=0.1" in variants and "mesh capture/mesh.vertices=600" in variants
    tasks = sweep.tasks(tmp_path, None)
    absent = sweep.not_applicable()
    assert len(tasks) == len(variants) * len(sweep.clips()) - len(absent)
    real = [c for c in sweep.clips() if c.startswith("real:")]
    assert all(("LK + Laplacian", c) in absent for c in real), "core swaps run on synthetic clips only"
    for task in tasks:
        load_graph(task.graph, task.inputs, list(task.overrides), task.out_dir)


def test_every_variant_of_the_stereo_sweep_compiles(tmp_path):
    sweep = load_sweep(GRAPHS / "ablations" / "stereo_sweep.yaml")
    variants = sweep.variants()
    assert "defaults" in variants and "matching window match.window=3" in variants
    for task in sweep.tasks(tmp_path, None):
        load_graph(task.graph, task.inputs, list(task.overrides), task.out_dir)
