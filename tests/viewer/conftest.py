"""A small real run folder for the viewer tests: the demo graph, 8 frames."""

from __future__ import annotations

from pathlib import Path

import pytest

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph

GRAPHS = Path(__file__).resolve().parents[2] / "graphs"


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("viewer_demo")
    graph = load_graph(
        GRAPHS / "demo.yaml",
        inputs={"frames": 8},
        out_dir=out,
        overrides=["mesh_out.sequence=null", "show.video=null"],
    )
    outcome = run_graph(graph, out, progress=False)
    assert outcome.status == "ok", outcome.error
    return out
