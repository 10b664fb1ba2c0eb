"""Every validation case reports file:line, node, field and a suggestion."""

from __future__ import annotations

import pytest

from nodeflow.errors import GraphInvalid


def problems(load, path, **kw) -> list[str]:
    with pytest.raises(GraphInvalid) as info:
        load(path, **kw)
    return [str(p) for p in info.value.problems]


def one(load, path, **kw) -> str:
    found = problems(load, path, **kw)
    assert len(found) == 1, found
    return found[0]


def test_malformed_yaml_names_the_line(load, write):
    path = write("nodes:\n  a: {type: Counter\n  b: [\n")
    msg = one(load, path)
    assert f"{path}:3" in msg and "malformed YAML" in msg


def test_unknown_node_type_suggests_near_names(load, write):
    path = write("""
        nodes:
          src:
            type: Countr
    """)
    msg = one(load, path)
    assert f"{path}:3" in msg and "node 'src'" in msg and "unknown node type 'Countr'" in msg
    assert "did you mean 'Counter'" in msg


def test_unknown_param_suggests_near_names(load, write):
    path = write("""
        nodes:
          src:
            type: Counter
            params:
              cuont: 5
    """)
    msg = one(load, path)
    assert f"{path}:5" in msg and "param 'cuont'" in msg and "did you mean 'count'" in msg


def test_param_of_wrong_type(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: many}}
    """)
    msg = one(load, path)
    assert f"{path}:2" in msg and "param 'count'" in msg and "valid integer" in msg and "'many'" in msg


def test_param_out_of_range(load, write):
    path = write("""
        nodes:
          src:
            type: Counter
            params:
              size: 0
    """)
    msg = one(load, path)
    assert f"{path}:5" in msg and "param 'size'" in msg and "greater than or equal to 1" in msg


def test_missing_required_input(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          scale:
            type: Affine
    """)
    msg = one(load, path)
    assert f"{path}:3" in msg and "node 'scale'" in msg and "missing required input 'x'" in msg


def test_reference_to_missing_node_and_port(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a:
            type: Affine
            inputs: {x: scr.value}
          b:
            type: Affine
            inputs: {x: src.valeu}
    """)
    found = problems(load, path)
    assert len(found) == 2
    assert f"{path}:5" in found[0] and "no node 'scr'" in found[0] and "did you mean 'src'" in found[0]
    assert f"{path}:8" in found[1] and "has no output 'valeu'" in found[1]
    assert "did you mean 'value'" in found[1]


def test_unknown_input_port(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a:
            type: Affine
            inputs: {x: src.value, xx: src.value}
    """)
    msg = one(load, path)
    assert "Affine has no input 'xx'" in msg and "did you mean 'x'" in msg


def test_port_shape_and_dtype_mismatch(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          pts:
            type: Points
            inputs: {x: src.value}
          mesh:
            type: Mesh3
            inputs: {vertices: pts.points}
          bad:
            type: Affine
            inputs: {x: pts.points}
    """)
    found = problems(load, path)
    assert len(found) == 2
    assert f"{path}:8" in found[0] and "dimension 2 is 2 here but 3 there" in found[0]
    assert f"{path}:11" in found[1] and "dtype is float32 here but float64 there" in found[1]


def test_duplicate_ids(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          src: {type: Counter, params: {count: 3}}
    """)
    msg = one(load, path)
    assert f"{path}:3" in msg and "duplicate key 'src'" in msg and "line 2" in msg


def test_cycle_without_back_edge_prints_the_cycle(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a:
            type: Add
            inputs: {a: src.value, b: c.out}
          b:
            type: Add
            inputs: {a: a.out}
          c:
            type: Add
            inputs: {a: b.out}
    """)
    msg = one(load, path)
    assert "cycle without a back edge" in msg
    assert "a -> b -> c -> a" in msg and "c.out@prev" in msg


def test_cycle_with_back_edge_is_valid(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a:
            type: Add
            inputs: {a: src.value, b: c.out@prev}
          c:
            type: Add
            inputs: {a: a.out}
    """)
    assert list(load(path).nodes) == ["src", "a", "c"]


def test_override_path_that_does_not_exist(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
    """)
    found = problems(load, path, overrides=["scr.count=3", "src.cuont=3", "nonsense"])
    assert len(found) == 3
    joined = "\n".join(found)
    assert "-s scr.count=3: no node 'scr' to override (did you mean 'src'?)" in joined
    assert "-s src.cuont=3: node 'src' param 'cuont': unknown parameter (did you mean 'count'?)" in joined
    assert "-s nonsense" in joined


def test_every_problem_is_reported_at_once(load, write):
    path = write("""
        nodes:
          src: {type: Countr}
          a: {type: Affine, params: {gian: 1}}
          b: {type: Affine, inputs: {x: zz.y}}
    """)
    assert len(problems(load, path)) == 4


def test_unknown_section_and_node_key(load, write):
    path = write("""
        nodse: {}
        nodes:
          src: {type: Counter, parms: {}}
    """)
    found = problems(load, path)
    assert any("unknown section 'nodse'" in f and "did you mean 'nodes'" in f for f in found)
    assert any("unknown key 'parms'" in f and "did you mean 'params'" in f for f in found)


def test_unknown_variable(load, write):
    path = write("""
        inputs: {frames: 10}
        nodes:
          src: {type: Counter, params: {count: "${frame}"}}
    """)
    msg = one(load, path)
    assert "unknown variable '${frame}'" in msg and "did you mean 'frames'" in msg


def test_required_graph_input_and_unknown_input(load, write):
    path = write("""
        inputs:
          frames: {required: true, description: how many}
        nodes:
          src: {type: Counter, params: {count: "${frames}"}}
    """)
    found = problems(load, path, inputs={"framse": "3"})
    assert any("required input 'frames' has no value" in f for f in found)
    assert any("no input 'framse'" in f and "did you mean 'frames'" in f for f in found)


def test_no_source(load, write):
    path = write("""
        nodes:
          a: {type: Affine}
    """)
    found = problems(load, path)
    assert any("no source node" in f for f in found)


def test_missing_static_file_and_flow_on_non_source(load, write):
    path = write("""
        nodes:
          src: {type: Counter, flow: {max_in_flight: 0}}
          a: {type: Affine, inputs: {x: src.value}, flow: {policy: block}}
    """)
    found = problems(load, path)
    assert any("flow 'max_in_flight'" in f for f in found)
    assert any("'flow' applies to source nodes only" in f for f in found)


def test_type_swap_with_incompatible_ports_is_reported(load, write):
    path = write("""
        nodes:
          src: {type: Counter}
          a: {type: Affine, inputs: {x: src.value}}
    """)
    graph = load(path, overrides=["a.type=Counted"])
    assert graph.nodes["a"].cls.type_name == "Counted"
    msg = "\n".join(problems(load, path, overrides=["a.type=Mesh3"]))
    assert "Mesh3 has no input 'x'" in msg
