"""The generated JSON Schema accepts valid graph files and rejects invalid ones."""

from __future__ import annotations

import jsonschema
import yaml

from nodeflow.schema import graph_schema


def _validator(registry):
    schema = graph_schema(registry)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_schema_accepts_a_valid_graph(registry):
    doc = yaml.safe_load("""
        inputs: {n: {default: 3}}
        nodes:
          src: {type: Counter, params: {count: "${n}"}, flow: {max_in_flight: 2}}
          a: {type: Affine, params: {gain: 2}, inputs: {x: src.value}}
          acc: {type: Add, inputs: {a: a.y, b: {from: acc.out, back_edge: true, initial: [0.0]}}}
          sub: {include: other.yaml, with: {k: 1}, inputs: {signal: a.y}}
        outputs: {y: a.y}
    """)
    assert list(_validator(registry).iter_errors(doc)) == []


def test_schema_rejects_bad_params_types_and_ports(registry):
    validator = _validator(registry)
    bad = [
        {"nodes": {"src": {"type": "Countr"}}},
        {"nodes": {"src": {"type": "Counter", "params": {"count": -1}}}},
        {"nodes": {"src": {"type": "Counter", "params": {"cuont": 1}}}},
        {"nodes": {"a": {"type": "Affine", "inputs": {"xx": "src.value"}}}},
        {"nodes": {"a": {"type": "Affine", "inputs": {"x": "not a ref"}}}},
        {"nodse": {}},
    ]
    for doc in bad:
        assert list(validator.iter_errors(doc)), doc
