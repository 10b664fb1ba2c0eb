"""Flow limiter: a fast live source in front of a slow node keeps a bounded backlog."""

from __future__ import annotations

import pytest

from nodeflow.stream import StreamRunner

LIVE = """
    nodes:
      cam:
        type: Counter
        params: {count: 60, rate_hz: 1000}
        flow: {max_in_flight: MAX, policy: POLICY}
      slow: {type: Sleep, params: {ms: 5}, inputs: {x: cam.index}}
    outputs: {index: slow.y}
"""


def _run(load, write, max_in_flight: int, policy: str):
    graph = load(write(LIVE.replace("MAX", str(max_in_flight)).replace("POLICY", policy)))
    runner = StreamRunner(graph)
    seen = [out["index"] for _, out in runner.run()]
    stats = runner.profiler.summary()["nodes"]["cam"]
    return seen, stats["dropped"], runner.feeds[0].max_in_flight_seen


@pytest.mark.parametrize("max_in_flight", [1, 3])
def test_drop_oldest_bounds_packets_in_flight(load, write, max_in_flight):
    seen, dropped, peak = _run(load, write, max_in_flight, "drop_oldest")
    assert peak <= max_in_flight
    assert dropped > 0 and len(seen) + dropped == 60
    assert seen == sorted(seen)
    if max_in_flight > 1:
        assert seen[-1] == 59, "with room to queue, the newest packet survives"


def test_drop_newest_keeps_the_earliest(load, write):
    seen, dropped, peak = _run(load, write, 2, "drop_newest")
    assert peak <= 2 and dropped > 0 and len(seen) + dropped == 60
    assert seen[:2] == [0, 1]


def test_block_applies_backpressure_and_loses_nothing(load, write):
    seen, dropped, peak = _run(load, write, 2, "block")
    assert dropped == 0 and seen == list(range(60)) and peak <= 2


def test_live_source_gets_a_default_drop_policy(load, write):
    text = LIVE.replace("        flow: {max_in_flight: MAX, policy: POLICY}\n", "")
    graph = load(write(text))
    runner = StreamRunner(graph)
    seen = [out["index"] for _, out in runner.run()]
    assert runner.feeds[0].max_in_flight_seen <= 2 and len(seen) < 60
