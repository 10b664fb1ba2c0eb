"""The streaming scheduler: one timestamp at a time, in strict order, bounded memory.

Sources are merged by timestamp (the smallest pending one next; sources with
equal timestamps contribute to the same step). For each timestamp every node
runs once its inputs for it are settled, in topological order; a node that
emits nothing simply leaves its outputs empty and its consumers skip that
timestamp, so nothing stalls. Packets are discarded once their timestamp is
done, except the latest value of each back edge, so memory does not grow with
the length of the clip.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

from nodeflow.flow import LimitedFeed, PulledFeed
from nodeflow.node import Node, RunContext, Source
from nodeflow.profile import Profiler
from nodeflow.runtime import (
    SourceCheck,
    StaticStore,
    Stepper,
    instantiate,
    open_node,
    shut_down,
    slot_map,
)
from nodeflow.validate import CompiledGraph, FlowSpec

LIVE_DEFAULT_FLOW = FlowSpec(max_in_flight=2, policy="drop_oldest")


class StreamRunner:
    """Runs a compiled graph frame by frame.

    Parameters
    ----------
    graph : CompiledGraph
    run : RunContext, optional
    profiler : Profiler, optional
    strict : bool
        Check every packet against its port type, not only the first per port.

    Examples
    --------
    >>> runner = StreamRunner(graph)                      # doctest: +SKIP
    >>> for timestamp, outputs in runner.run(): ...       # doctest: +SKIP
    """

    def __init__(self, graph: CompiledGraph, run: RunContext | None = None,
                 profiler: Profiler | None = None, strict: bool = False):
        self.graph = graph
        self.run_context = run or RunContext(mode="stream")
        self.profiler = profiler or Profiler("stream")
        self.instances: dict[str, Node] = instantiate(graph, self.run_context)
        self.slots = slot_map(graph)
        self.strict = strict
        inner = [nid for nid in graph.nodes if not graph.nodes[nid].cls.is_source]
        self.stepper = Stepper(graph, self.instances, inner, self.slots, self.profiler, strict)
        self.feeds: list[Any] = []
        self.opened: list[Node] = []
        self.timestamps_done = 0

    def total(self) -> int | None:
        """Number of timestamps if every source knows its length (for progress bars)."""
        lengths = [self.instances[s].length() for s in self.graph.sources]
        return max(lengths) if lengths and None not in lengths else None

    def reset(self) -> None:
        """Reset every node's temporal state and the back edges' values."""
        for node in self.instances.values():
            node.reset()
        self.stepper.reset()

    def _open(self) -> None:
        statics = StaticStore()
        for nid in self.graph.nodes:
            open_node(self.graph, self.instances, statics, nid)
            self.opened.append(self.instances[nid])
        for nid in self.graph.sources:
            source = self.instances[nid]
            assert isinstance(source, Source)
            flow = self.graph.nodes[nid].flow or (LIVE_DEFAULT_FLOW if source.live else None)
            stats = self.profiler.node(nid, source.type_name)
            packets = iter(source.packets())
            if flow is None:
                self.feeds.append(PulledFeed(nid, source.type_name, packets, stats))
            else:
                self.feeds.append(LimitedFeed(nid, source.type_name, packets, stats,
                                              flow.max_in_flight, flow.policy))

    def run(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """Yield ``(timestamp, graph outputs present at it)`` for every timestamp.

        Nodes are opened on the first call and closed when the iteration ends,
        fails or is abandoned (also on Ctrl-C).
        """
        graph, slots = self.graph, self.slots
        out_slots = {name: slots[ref] for name, ref in graph.outputs.items()}
        source_ports = {nid: {p: slots[(nid, p)] for p in graph.nodes[nid].cls.output_ports}
                        for nid in graph.sources}
        n_slots = len(slots)
        try:
            self._open()
            checks = [SourceCheck(graph, self.instances[feed.node_id], self.strict)
                      for feed in self.feeds]
            heads: dict[int, Any] = {}
            live = list(range(len(self.feeds)))
            clock = time.perf_counter_ns
            while True:
                for i in list(live):
                    if i not in heads:
                        item = self.feeds[i].next()
                        if item is None:
                            live.remove(i)
                        else:
                            heads[i] = checks[i].packet(item)
                if not heads:
                    break
                t0 = clock()
                ts = min(h[0] for h in heads.values())
                values: list[Any] = [None] * n_slots
                taken = [i for i, h in heads.items() if h[0] == ts]
                for i in taken:
                    ports = source_ports[self.feeds[i].node_id]
                    for port, value in heads.pop(i)[1].items():
                        values[ports[port]] = value
                self.stepper.step(ts, values)
                for i in taken:
                    self.feeds[i].done()
                self.profiler.frame_samples.append(clock() - t0)
                self.timestamps_done += 1
                yield ts, {name: values[s] for name, s in out_slots.items() if values[s] is not None}
        except BaseException as exc:
            self._shut(exc)
            raise
        self._shut(None)

    def _shut(self, error: BaseException | None) -> None:
        for feed in self.feeds:
            feed.stop()
        try:
            shut_down(self.run_context, self.opened, error, started=self.timestamps_done > 0)
        finally:
            self.profiler.finish()
