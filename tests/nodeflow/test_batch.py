"""Batch mode: same results as streaming, caching by counting executions."""

from __future__ import annotations

import numpy as np
import pytest

from nodeflow.batch import BatchRunner
from nodeflow.cache import Cache
from nodeflow.errors import NodeFailed
from nodeflow.stream import StreamRunner

from .conftest import EXECUTIONS, LIFECYCLE

MIXED = """
    nodes:
      a: {type: Ticks, params: {timestamps: [0, 1, 2, 3, 5, 8, 9, 12]}}
      b: {type: Ticks, params: {timestamps: [1, 3, 4, 8, 12]}}
      scale: {type: Affine, params: {gain: 0.5, offset: 2}, inputs: {x: a.value}}
      sparse: {type: Every, params: {k: 2}, inputs: {x: scale.y}}
      both: {type: Add, inputs: {a: sparse.y, b: b.value}}
      acc:
        type: Add
        inputs: {a: scale.y, b: {from: loop2.out, back_edge: true, initial: [1.0]}}
      loop2: {type: Add, inputs: {a: acc.out, b: b.value}}
      state: {type: Stateful, inputs: {x: both.out}}
      held: {type: Add, inputs: {a: a.value, b: sparse.y@latest}}
      waits: {type: Sum2, inputs: {a: a.value, b: sparse.y@latest}}
      inloop: {type: Add, inputs: {a: loop2.out, b: {from: b.value, latest: true, initial: [0.5]}}}
    outputs:
      held: held.out
      waits: waits.out
      inloop: inloop.out
      scale: scale.y
      sparse: sparse.y
      both: both.out
      acc: acc.out
      loop2: loop2.out
      state: state.n
"""


def _as_lists(pairs):
    return [(ts, np.asarray(v).tolist()) for ts, v in pairs]


def test_stream_and_batch_give_the_same_results(load, write):
    graph = load(write(MIXED))
    streamed: dict[str, list] = {name: [] for name in graph.outputs}
    for ts, outs in StreamRunner(graph).run():
        for name, value in outs.items():
            streamed[name].append((ts, value))
    batch = BatchRunner(graph).run()
    for name in graph.outputs:
        got = list(zip(batch.outputs[name].timestamps, batch.outputs[name].values, strict=True))
        assert _as_lists(got) == _as_lists(streamed[name]), name
        assert got, name


def test_batch_vectorised_node_reports_vectorised(load, write):
    graph = load(write("""
        nodes:
          src: {type: Counter, params: {count: 50, size: 2}}
          a: {type: Affine, params: {gain: 2}, inputs: {x: src.value}}
        outputs: {y: a.y}
    """))
    runner = BatchRunner(graph)
    result = runner.run()
    assert len(result.outputs["y"]) == 50
    summary = runner.profiler.summary()["nodes"]["a"]
    assert summary["vectorised"] and summary["calls"] == 50


CHAIN = """
    nodes:
      src: {type: Ticks, params: {timestamps: [0, 1, 2, 3, 4]}}
      first: {type: Counted, params: {gain: 2}, inputs: {x: src.value}}
      second: {type: Counted, params: {gain: 3}, inputs: {x: first.y}}
      third: {type: Counted, params: {gain: 5}, inputs: {x: second.y}}
      side: {type: Counted, params: {gain: 7}, inputs: {x: src.value}}
    outputs: {third: third.y, side: side.y}
"""


def test_changing_one_param_reexecutes_only_that_node_and_downstream(load, write, tmp_path):
    path = write(CHAIN)
    cache = Cache(tmp_path / "cache")
    first = BatchRunner(load(path), cache=cache).run()
    assert set(first.status.values()) == {"ran"}
    assert dict(EXECUTIONS) == {"src": 5, "first": 5, "second": 5, "third": 5, "side": 5}

    EXECUTIONS.clear()
    again = BatchRunner(load(path), cache=cache).run()
    assert set(again.status.values()) == {"cached"} and sum(EXECUTIONS.values()) == 0
    assert again.outputs["third"].values[-1].tolist() == [4.0 * 30]

    EXECUTIONS.clear()
    changed = BatchRunner(load(path, overrides=["second.gain=4"]), cache=cache).run()
    assert changed.status == {"src": "cached", "first": "cached", "second": "ran",
                              "third": "ran", "side": "cached"}
    assert dict(EXECUTIONS) == {"second": 5, "third": 5}
    assert changed.outputs["third"].values[-1].tolist() == [4.0 * 40]


def test_cache_key_changes_with_code_version(load, write, tmp_path, registry):
    from .conftest import Counted

    path = write(CHAIN)
    cache = Cache(tmp_path / "cache")
    BatchRunner(load(path), cache=cache).run()
    EXECUTIONS.clear()
    try:
        Counted.version = "2"
        result = BatchRunner(load(path), cache=cache).run()
    finally:
        Counted.version = "1"
    assert result.status["src"] == "cached" and result.status["first"] == "ran"


def test_corrupt_cache_entry_is_recomputed(load, write, tmp_path):
    path = write(CHAIN)
    cache = Cache(tmp_path / "cache")
    BatchRunner(load(path), cache=cache).run()
    for entry in (tmp_path / "cache").rglob("*.pkl"):
        entry.write_bytes(b"not a pickle")
    EXECUTIONS.clear()
    result = BatchRunner(load(path), cache=cache).run()
    assert set(result.status.values()) == {"ran"}


def test_failing_node_in_batch_names_id_and_timestamp(load, write):
    graph = load(write("""
        nodes:
          src: {type: Counter, params: {count: 10}}
          bad: {type: FailAt, params: {at: 7}, inputs: {x: src.value}}
    """))
    with pytest.raises(NodeFailed) as info:
        BatchRunner(graph).run()
    assert info.value.node_id == "bad" and info.value.timestamp == 7


LIFE_CHAIN = """
    nodes:
      src: {type: Ticks, params: {timestamps: [0, 1, 2]}}
      first: {type: Lifecycle, inputs: {x: src.value}}
      second: {type: Lifecycle, params: {fail_open: FAIL}, inputs: {x: first.y}}
      third: {type: Lifecycle, inputs: {x: second.y}}
    outputs: {y: third.y}
"""


def _run_mode(graph, mode):
    if mode == "stream":
        list(StreamRunner(graph).run())
    else:
        BatchRunner(graph).run()


@pytest.mark.parametrize("mode", ["stream", "batch"])
def test_both_modes_open_and_close_every_node_once(load, write, mode):
    _run_mode(load(write(LIFE_CHAIN.replace("FAIL", "false"))), mode)
    opened = [nid for event, nid in LIFECYCLE if event == "open"]
    closed = [nid for event, nid in LIFECYCLE if event == "close"]
    assert opened == ["first", "second", "third"]
    assert sorted(closed) == sorted(opened)


@pytest.mark.parametrize("mode", ["stream", "batch"])
def test_only_nodes_whose_open_returned_are_closed(load, write, mode):
    graph = load(write(LIFE_CHAIN.replace("FAIL", "true")))
    with pytest.raises(NodeFailed, match="second"):
        _run_mode(graph, mode)
    assert ("open", "third") not in LIFECYCLE
    assert [nid for event, nid in LIFECYCLE if event == "close"] == ["first"]


BAD_SOURCE_PACKETS = [
    ("not a pair", "must yield"),
    ((1.5j, {}), "is not an integer"),
    ((0, {"nope": 1}), "undeclared output 'nope'"),
]


@pytest.mark.parametrize("mode", ["stream", "batch"])
@pytest.mark.parametrize(("packet", "message"), BAD_SOURCE_PACKETS)
def test_both_modes_check_source_packets_alike(load, write, registry, mode, packet, message):
    from nodeflow.node import Source
    from nodeflow.ports import Array, Output

    class Odd(Source):
        value = Output(Array(("N",), "float64"))

        def packets(self):
            yield packet

    registry.register(Odd)
    graph = load(write("""
        nodes:
          src: {type: Odd}
          first: {type: Lifecycle, inputs: {x: src.value}}
        outputs: {y: first.y}
    """))
    with pytest.raises(NodeFailed, match=message):
        _run_mode(graph, mode)
