"""nodeflow.run: outputs in memory, nothing written unless asked, sources fed from Python."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nodeflow.api import run
from nodeflow.errors import GraphInvalid, NodeFailed

GRAPH = """
    inputs:
      count: {required: true}
    nodes:
      src: {type: Counter, params: {count: "${count}"}}
      a: {type: Affine, params: {gain: 2.0}, inputs: {x: src.value}}
      sparse: {type: Every, params: {k: 2}, inputs: {x: a.y}}
      csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: a.y}}
    outputs: {y: a.y, sparse: sparse.y}
"""


def test_outputs_come_back_in_memory_and_nothing_is_written(write, registry, tmp_path, monkeypatch):
    path = write(GRAPH)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    result = run(path, inputs={"count": 5}, registry=registry)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    np.testing.assert_array_equal(result.array("y")[:, 0], 2.0 * np.arange(5))
    assert result.timestamps == [0, 1, 2, 3, 4]
    sparse = result.array("sparse")[:, 0]
    np.testing.assert_array_equal(sparse[::2], [0, 4, 8])
    assert np.isnan(sparse[1::2]).all()
    assert [v[0] for v in result.values("sparse")] == [0, 4, 8] and result.last("y")[0] == 8


def test_batch_mode_gives_the_same_outputs(write, registry):
    path = write(GRAPH)
    stream = run(path, inputs={"count": 6}, registry=registry)
    batch = run(path, inputs={"count": 6}, mode="batch", registry=registry)
    for name in ("y", "sparse"):
        np.testing.assert_array_equal(stream.array(name), batch.array(name))


def test_a_source_fed_from_python_needs_none_of_its_inputs(write, registry):
    result = run(write(GRAPH), sources={"src": [np.array([float(i)]) for i in (3, 1, 4)]},
                 outputs=["y"], registry=registry)
    np.testing.assert_array_equal(result.array("y")[:, 0], [6, 2, 8])
    with pytest.raises(NodeFailed, match="does not match its declared type"):
        run(write(GRAPH), sources={"src": ["not an array"]}, outputs=["y"], registry=registry)


def test_wrong_names_are_graph_errors(write, registry):
    path = write(GRAPH)
    with pytest.raises(GraphInvalid, match="no graph output 'z'"):
        run(path, inputs={"count": 2}, outputs=["z"], registry=registry)
    with pytest.raises(GraphInvalid, match="'a' in sources is not a source node"):
        run(path, inputs={"count": 2}, sources={"a": []}, registry=registry)
    with pytest.raises(GraphInvalid, match="input 'count'"):
        run(path, registry=registry)


def test_with_out_dir_every_node_runs_and_writes_there(write, registry, tmp_path):
    out = tmp_path / "out"
    result = run(write(GRAPH), inputs={"count": 3}, out_dir=out, registry=registry)
    assert len((out / "rows.csv").read_text().splitlines()) == 4
    assert result.written == [out / "rows.csv"]
    assert json.loads((out / "manifest.json").read_text())["status"] == "ok"


def test_an_unset_input_a_kept_node_needs_is_refused_even_with_sources(write, registry, tmp_path):
    graph = write("""
        inputs:
          count: {required: true}
          name: {required: true}
        nodes:
          src: {type: Counter, params: {count: "${count}"}}
          csv: {type: CsvWriter, params: {path: "${name}"}, inputs: {x: src.value}}
        outputs: {y: src.value}
    """)
    with pytest.raises(GraphInvalid, match="input 'name' is required"):
        run(graph, sources={"src": [np.array([1.0])]}, out_dir=tmp_path / "out", registry=registry)
