"""The shipped sweeps (capture, stereo): every variant on every clip is a valid graph."""

from __future__ import annotations

from nodeflow.graph import load_graph
from nodeflow.sweep import load_sweep
from tests.nodes.test_graphs import GRAPHS


def test_every_variant_of_the_capture_sweep_compiles(tmp_path):
    sweep = load_sweep(GRAPHS / "ablations" / "capture_sweep.yaml")
    variants = sweep.variants()
    assert "full: LK + PF + Laplacian + LM (defaults)" in variants
    assert "LM capture/lm.lam=0.1" in variants and "mesh capture/mesh.vertices=600" in variants
    tasks = sweep.tasks(tmp_path, None)
    assert len(tasks) == len(variants) * len(sweep.clips())
    for task in tasks:
        load_graph(task.graph, task.inputs, list(task.overrides), task.out_dir)


def test_every_variant_of_the_stereo_sweep_compiles(tmp_path):
    sweep = load_sweep(GRAPHS / "ablations" / "stereo_sweep.yaml")
    variants = sweep.variants()
    assert "defaults" in variants and "matching window match.window=3" in variants
    for task in sweep.tasks(tmp_path, None):
        load_graph(task.graph, task.inputs, list(task.overrides), task.out_dir)
