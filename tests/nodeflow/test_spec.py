"""Graph files: variables, environment, includes (subgraphs), overrides, type swaps."""

from __future__ import annotations

import numpy as np
import pytest

from nodeflow.errors import GraphInvalid
from nodeflow.stream import StreamRunner


def test_inputs_and_vars_substitute_keeping_types(load, write):
    path = write("""
        inputs:
          frames: {default: 5}
          gain: 2
        vars:
          offset: 1.5
          label: "g${gain}"
        nodes:
          src: {type: Counter, params: {count: "${frames}"}}
          a: {type: Affine, params: {gain: "${gain}", offset: "${offset}"}, inputs: {x: src.value}}
          w: {type: CsvWriter, params: {path: "${label}/${out}.csv"}, inputs: {x: a.y}}
    """)
    graph = load(path, inputs={"frames": "7"}, out_dir="run")
    assert graph.nodes["src"].params.count == 7
    assert graph.nodes["a"].params.gain == 2.0 and graph.nodes["a"].params.offset == 1.5
    assert graph.nodes["w"].params.path == "g2/run.csv"
    assert graph.spec.input_values == {"frames": 7, "gain": 2}


def test_environment_variables(load, write, monkeypatch):
    monkeypatch.setenv("NF_TEST_COUNT", "4")
    path = write("""
        nodes:
          src: {type: Counter, params: {count: "${env:NF_TEST_COUNT}"}}
    """)
    assert load(path).nodes["src"].params.count == 4
    monkeypatch.delenv("NF_TEST_COUNT")
    with pytest.raises(GraphInvalid, match="environment variable 'NF_TEST_COUNT' is not set"):
        load(path)


SUB = """
    inputs:
      gain: {default: 1.0}
    stream_inputs: [signal]
    nodes:
      scale: {type: Affine, params: {gain: "${gain}"}, inputs: {x: inputs.signal}}
      acc: {type: Add, inputs: {a: scale.y, b: acc.out@prev}}
    outputs:
      total: acc.out
      scaled: scale.y
"""


def test_include_flattens_a_subgraph_with_prefixed_ids(load, write):
    write(SUB, "sub.yaml")
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 4}}
          left: {include: sub.yaml, with: {gain: 2.0}, inputs: {signal: src.value}}
          right: {include: sub.yaml, inputs: {signal: left.scaled}}
          out: {type: Affine, inputs: {x: right.total}}
        outputs: {left: left.total, right: out.y}
    """)
    graph = load(path)
    assert set(graph.nodes) == {"src", "left/scale", "left/acc", "right/scale", "right/acc", "out"}
    assert graph.nodes["left/scale"].params.gain == 2.0
    assert graph.nodes["right/scale"].inputs["x"].src == "left/scale"
    results = [out for _, out in StreamRunner(graph).run()]
    np.testing.assert_allclose([r["left"][0] for r in results], [0, 2, 6, 12])
    np.testing.assert_allclose([r["right"][0] for r in results], [0, 2, 6, 12])


def test_overrides_reach_nodes_inside_includes(load, write):
    write(SUB, "sub.yaml")
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 2}}
          sub: {include: sub.yaml, inputs: {signal: src.value}}
    """)
    graph = load(path, overrides=["sub/scale.gain=3", "src.params.count=5"])
    assert graph.nodes["sub/scale"].params.gain == 3.0 and graph.nodes["src"].params.count == 5
    assert graph.spec.as_dict()["nodes"]["sub/scale"]["params"]["gain"] == 3


def test_include_problems_name_the_included_file(load, write):
    write(SUB.replace("type: Affine", "type: Afine"), "sub.yaml")
    path = write("""
        nodes:
          src: {type: Counter}
          sub: {include: sub.yaml, inputs: {signal: src.value, sigal: src.value}}
          more: {include: missing.yaml}
          use: {type: Affine, inputs: {x: sub.totl}}
    """)
    with pytest.raises(GraphInvalid) as info:
        load(path)
    text = str(info.value)
    assert "sub.yaml:5: node 'sub/scale': unknown node type 'Afine'" in text
    assert "has no stream input 'sigal'" in text and "did you mean 'signal'" in text
    assert "included graph file not found" in text
    assert "included graph 'sub' has no output 'totl'" in text and "did you mean 'total'" in text


def test_include_cycle_is_reported(load, write):
    write("nodes:\n  again: {include: b.yaml}\n", "a.yaml")
    write("nodes:\n  back: {include: a.yaml}\n", "b.yaml")
    path = write("nodes:\n  src: {type: Counter}\n  x: {include: a.yaml}\n")
    with pytest.raises(GraphInvalid, match=r"include cycle: graph\.yaml -> a\.yaml -> b\.yaml -> a\.yaml"):
        load(path)


def test_stream_input_reference_in_top_level_graph(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a: {type: Affine, inputs: {x: inputs.frame}}
    """)
    with pytest.raises(GraphInvalid, match="only an included graph receives"):
        load(path)


def test_back_edge_initial_must_fit_the_port(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          acc: {type: Add, inputs: {a: src.value, b: {from: acc.out, back_edge: true, initial: abc}}}
    """)
    with pytest.raises(GraphInvalid, match="initial value"):
        load(path)
    forward = write("""
        nodes:
          src: {type: Counter}
          a: {type: Affine, inputs: {x: {from: src.value, initial: [1.0]}}}
    """, "forward.yaml")
    with pytest.raises(GraphInvalid, match="'initial' applies to back edges and latest"):
        load(forward)


def test_include_with_values_see_the_including_graphs_variables(load, write):
    write(SUB, "sub.yaml")
    path = write("""
        inputs: {g: 4.0}
        nodes:
          src: {type: Counter, params: {count: 2}}
          sub: {include: sub.yaml, with: {gain: "${g}"}, inputs: {signal: src.value}}
    """)
    assert load(path, inputs={"g": "5"}).nodes["sub/scale"].params.gain == 5.0
