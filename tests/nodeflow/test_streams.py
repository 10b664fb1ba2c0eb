"""Batch streams keep large packets on disk: memory does not grow with the clip; the cache keeps them."""

from __future__ import annotations

import gc

import numpy as np

from nodeflow.batch import BatchRunner
from nodeflow.cache import Cache
from nodeflow.node import RunContext
from nodeflow.stream import StreamRunner
from nodeflow.streams import SPILL_BYTES, Stream, StreamLookup


def test_large_packets_go_to_a_file_small_ones_stay_in_memory(tmp_path):
    stream = Stream(tmp_path)
    big = [np.full(SPILL_BYTES // 8 + 10, float(i)) for i in range(5)]
    for i, value in enumerate(big):
        stream.append(2 * i, value)
    stream.append(20, np.zeros(3))
    files = list(tmp_path.glob(".spill-*.bin"))
    assert len(files) == 1 and files[0].stat().st_size > 5 * SPILL_BYTES
    assert stream.values.spilled() and len(stream) == 6
    lookup = StreamLookup(stream)
    np.testing.assert_array_equal(lookup.get(4), big[2])
    assert lookup.get(5) is None
    np.testing.assert_array_equal(list(stream.values)[-1], np.zeros(3))
    del stream, lookup
    gc.collect()
    assert not list(tmp_path.glob(".spill-*.bin"))


def test_a_spilled_stream_goes_through_the_cache_without_being_loaded(tmp_path):
    stream = Stream(tmp_path / "run")
    (tmp_path / "run").mkdir()
    values = [np.arange(SPILL_BYTES // 4, dtype=np.float64) + i for i in range(3)]
    for i, v in enumerate(values):
        stream.append(i, v)
    cache = Cache(tmp_path / "cache")
    assert cache.put("ab" * 32, {("n", "x"): stream})
    del stream
    gc.collect()
    back = cache.get("ab" * 32)[("n", "x")]
    assert back.timestamps == [0, 1, 2]
    for got, want in zip(back.values, values, strict=True):
        np.testing.assert_array_equal(got, want)
    assert list((tmp_path / "cache").rglob("*.bin"))


BIG = """
    nodes:
      src: {type: Counter, params: {count: 30, size: 20000}}
      a: {type: Affine, params: {gain: 0.5}, inputs: {x: src.value}}
      held: {type: Add, inputs: {a: a.y, b: {from: acc.y, back_edge: true, initial: [0.0]}}}
      acc: {type: Identity, inputs: {x: held.out}}
    outputs: {a: a.y, acc: acc.y}
"""


def test_batch_with_spilled_packets_gives_the_streaming_results(load, write, tmp_path):
    graph = load(write(BIG))
    streamed = {name: [] for name in graph.outputs}
    for _, outs in StreamRunner(graph).run():
        for name, value in outs.items():
            streamed[name].append(value)
    out = tmp_path / "out"
    out.mkdir()
    cache = Cache(tmp_path / "cache")
    for _ in range(2):
        result = BatchRunner(graph, RunContext(out, "batch"), cache=cache).run()
        assert result.outputs["a"].values.spilled()
        for name in graph.outputs:
            got = list(result.outputs[name].values)
            assert len(got) == 30
            for g, s in zip(got, streamed[name], strict=True):
                np.testing.assert_array_equal(g, s)
    assert set(result.status.values()) == {"cached"}
