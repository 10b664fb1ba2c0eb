"""The batch scheduler: each node over a whole clip at once, with a cache.

Nodes run in topological order, each over every timestamp of the clip
(vectorised when the node implements ``process_batch``). A feedback loop
(nodes joined by back edges) cannot be run node by node, so it runs
timestamp by timestamp with the same :class:`~nodeflow.runtime.Stepper` the
streaming scheduler uses; the results of both modes are therefore the same.
Outputs are cached (see :mod:`nodeflow.cache`); a run re-executes only the
nodes whose key changed, and its report says which were served from cache.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import networkx as nx

from nodeflow import __version__
from nodeflow.cache import Cache, code_hash, digest, file_token
from nodeflow.errors import NodeFailed
from nodeflow.node import Node, RunContext, Source
from nodeflow.profile import Profiler
from nodeflow.runtime import (
    InputRule,
    OutputCheck,
    SourceCheck,
    StaticStore,
    Stepper,
    call_process,
    instantiate,
    open_node,
    shut_down,
    slot_map,
)
from nodeflow.signals import Interrupted
from nodeflow.streams import Stream, StreamLookup
from nodeflow.validate import CompiledGraph


@dataclass
class BatchResult:
    """Graph outputs as streams, and per node ``"ran"`` or ``"cached"``."""

    outputs: dict[str, Stream]
    status: dict[str, str]
    keys: dict[str, str]


class BatchRunner:
    """Runs a compiled graph over a whole clip.

    Parameters
    ----------
    graph : CompiledGraph
    run : RunContext, optional
    profiler : Profiler, optional
    cache : Cache, optional
        Where outputs are looked up and stored; None disables caching.
    strict : bool
        Check every packet against its port type.
    stop : callable, optional
        Asked before each node (or feedback loop); True stops the run with
        :class:`~nodeflow.signals.Interrupted`.
    """

    def __init__(self, graph: CompiledGraph, run: RunContext | None = None,
                 profiler: Profiler | None = None, cache: Cache | None = None,
                 strict: bool = False, stop: Callable[[], bool] | None = None):
        self.graph = graph
        self.run_context = run or RunContext(mode="batch")
        self.profiler = profiler or Profiler("batch")
        self.cache = cache
        self.strict = strict
        self.stop = stop
        self.spill_folder = self.run_context.out_dir
        self.slots = slot_map(graph)
        self.instances: dict[str, Node] = instantiate(graph, self.run_context)
        self.units = self._units()
        self.keys: dict[str, str] = {}
        self.unit_keys: list[str] = [self._unit_key(unit) for unit in self.units]

    def _units(self) -> list[list[str]]:
        """Groups of nodes to run together: single nodes, or a whole feedback loop."""
        g = self.graph
        order = {nid: i for i, nid in enumerate(g.nodes)}
        cond = nx.condensation(g.full)
        members = cond.graph["mapping"]
        groups: dict[int, list[str]] = {}
        for nid, comp in members.items():
            groups.setdefault(comp, []).append(nid)
        for comp in groups.values():
            comp.sort(key=order.__getitem__)
        ranked = nx.lexicographical_topological_sort(
            cond, key=lambda c: (not g.nodes[groups[c][0]].cls.is_source, order[groups[c][0]]))
        return [groups[c] for c in ranked]

    def _descriptor(self, nid: str, members: set[str]) -> list:
        cn = self.graph.nodes[nid]
        inputs = []
        for port, e in sorted(cn.inputs.items()):
            src = ["loop", e.src] if e.src in members else self.keys[e.src]
            inputs.append([port, src, e.src_port, e.back_edge, e.latest, repr(e.initial)])
        statics = {k: file_token(v) for k, v in sorted(cn.spec.static.items())}
        return [cn.cls.type_name, code_hash(cn.cls), cn.cls.version,
                cn.params.model_dump(mode="json"), statics, self.instances[nid].cache_token(),
                inputs]

    def _unit_key(self, unit: list[str]) -> str:
        members = set(unit)
        if self._is_loop(unit):
            key = digest([__version__, [[nid, *self._descriptor(nid, members)] for nid in unit]])
            for nid in unit:
                self.keys[nid] = digest([key, nid])
        else:
            key = digest([__version__, self._descriptor(unit[0], members)])
            self.keys[unit[0]] = key
        return key

    def _is_loop(self, unit: list[str]) -> bool:
        nid = unit[0]
        return (len(unit) > 1 or self.graph.full.has_edge(nid, nid)
                or any(e.back_edge for e in self.graph.nodes[nid].inputs.values()))

    def _cacheable(self, unit: list[str]) -> bool:
        if self.cache is None:
            return False
        for nid in unit:
            node = self.instances[nid]
            if not node.cacheable or (isinstance(node, Source) and node.live):
                return False
        return True

    def run(self) -> BatchResult:
        """Run every node (or take it from the cache) and return the graph outputs."""
        g = self.graph
        consumers: dict[tuple[str, str], int] = {}
        for e in g.edges:
            consumers[(e.src, e.src_port)] = consumers.get((e.src, e.src_port), 0) + 1
        keep = set(g.outputs.values())
        streams: dict[tuple[str, str], Stream] = {}
        status: dict[str, str] = {}
        statics = StaticStore()
        opened: list[Node] = []
        all_ts: list[int] = []
        try:
            for unit, key in zip(self.units, self.unit_keys, strict=True):
                if self.stop is not None and self.stop():
                    raise Interrupted()
                cacheable = self._cacheable(unit)
                produced = self.cache.get(key) if cacheable else None
                if produced is not None:
                    for nid in unit:
                        status[nid] = "cached"
                        self.profiler.node(nid, g.nodes[nid].cls.type_name).cached = True
                else:
                    for nid in unit:
                        open_node(g, self.instances, statics, nid)
                        opened.append(self.instances[nid])
                        status[nid] = "ran"
                    produced = self._execute(unit, streams, all_ts)
                    if cacheable:
                        self.cache.put(key, produced)
                streams.update(produced)
                if g.nodes[unit[0]].cls.is_source:
                    all_ts = sorted(set(all_ts).union(*(s.timestamps for s in produced.values())))
                    self.profiler.timestamps = len(all_ts)
                for nid in unit:
                    for e in g.nodes[nid].inputs.values():
                        ref = (e.src, e.src_port)
                        consumers[ref] -= 1
                        if consumers[ref] == 0 and ref not in keep:
                            streams.pop(ref, None)
        except BaseException as exc:
            try:
                shut_down(self.run_context, opened, exc, started=bool(all_ts))
            finally:
                self.profiler.finish()
            raise
        try:
            shut_down(self.run_context, opened, None)
        finally:
            self.profiler.finish()
        outputs = {name: streams[ref] if ref in streams else Stream() for name, ref in g.outputs.items()}
        return BatchResult(outputs, status, dict(self.keys))

    def _execute(self, unit: list[str], streams: dict[tuple[str, str], Stream],
                 all_ts: list[int]) -> dict[tuple[str, str], Stream]:
        node = self.instances[unit[0]]
        if isinstance(node, Source):
            return self._run_source(node)
        if self._is_loop(unit):
            return self._run_loop(unit, streams, all_ts)
        return self._run_whole(node, streams, all_ts)

    def _run_source(self, node: Source) -> dict[tuple[str, str], Stream]:
        ports = node.output_ports
        out = {(node.id, p): Stream(self.spill_folder) for p in ports}
        ticks = out[(node.id, "")] = Stream()
        stats = self.profiler.node(node.id, node.type_name)
        check = SourceCheck(self.graph, node, self.strict)
        it = iter(node.packets())
        while True:
            t0 = time.perf_counter_ns()
            try:
                item = next(it)
            except StopIteration:
                break
            except Exception as exc:
                raise NodeFailed(node.id, node.type_name, check.last, exc) from exc
            stats.add(time.perf_counter_ns() - t0)
            ts, values = check.packet(item)
            ticks.append(ts, None)
            for port, value in values.items():
                if value is not None:
                    out[(node.id, port)].append(ts, value)
        return out

    def _run_whole(self, node: Node, streams: dict[tuple[str, str], Stream],
                   all_ts: list[int]) -> dict[tuple[str, str], Stream]:
        cn = self.graph.nodes[node.id]
        slots = self.slots
        rule = InputRule(self.graph, node.id, slots)
        lookups = [(slots[(e.src, e.src_port)], StreamLookup(streams[(e.src, e.src_port)]))
                   for e in cn.inputs.values()]
        produced = {(node.id, port): Stream(self.spill_folder) for port in cn.cls.output_ports}
        stats = self.profiler.node(node.id, node.type_name)
        vectorised = cn.cls.overrides_batch()
        check = OutputCheck(self.graph, node, self.strict,
                            what="process_batch()" if vectorised else "process()")
        values: dict[int, Any] = {}
        timestamps: list[int] = []
        inputs: dict[str, list[Any]] = {port: [] for port in cn.cls.input_ports}
        for ts in all_ts:
            for slot, lookup in lookups:
                values[slot] = lookup.get(ts)
            kwargs = rule.inputs_at(values)
            rule.advance(values)
            if kwargs is None:
                continue
            if vectorised:
                timestamps.append(ts)
                for port, value in kwargs.items():
                    inputs[port].append(value)
                continue
            for port, value in call_process(node, kwargs, ts, check, stats).items():
                if value is not None:
                    produced[(node.id, port)].append(ts, value)
        if vectorised:
            self._vectorised(node, timestamps, inputs, check, produced)
        return produced

    def _vectorised(self, node: Node, timestamps: list[int], inputs: dict[str, list[Any]],
                    check: OutputCheck, produced: dict[tuple[str, str], Stream]) -> None:
        """Run a node's own ``process_batch`` over the clip and store its outputs."""
        stats = self.profiler.node(node.id, node.type_name)
        t0 = time.perf_counter_ns()
        try:
            result = node.process_batch(timestamps, inputs)
        except Exception as exc:
            raise NodeFailed(node.id, node.type_name, None, exc) from exc
        stats.add(time.perf_counter_ns() - t0, frames=len(timestamps))
        stats.vectorised = True
        for port, values_of_port in result.items():
            if (node.id, port) not in produced:
                check.value(port, None, 0)
            if len(values_of_port) != len(timestamps):
                raise check.fail(None, ValueError(
                    f"process_batch() returned '{port}' with {len(values_of_port)} values "
                    f"for {len(timestamps)} timestamps"))
            for ts, value in zip(timestamps, values_of_port, strict=True):
                check.value(port, value, ts)
                if value is not None:
                    produced[(node.id, port)].append(ts, value)

    def _run_loop(self, unit: list[str], streams: dict[tuple[str, str], Stream],
                  all_ts: list[int]) -> dict[tuple[str, str], Stream]:
        g = self.graph
        slots = self.slots
        stepper = Stepper(g, self.instances, unit, slots, self.profiler, self.strict)
        members = set(unit)
        external = {(e.src, e.src_port) for nid in unit for e in g.nodes[nid].inputs.values()
                    if e.src not in members}
        lookups = {ref: (slots[ref], StreamLookup(streams[ref])) for ref in external}
        own = [(nid, p) for nid in unit for p in g.nodes[nid].cls.output_ports]
        produced = {ref: Stream(self.spill_folder) for ref in own}
        n_slots = len(slots)
        for ts in all_ts:
            values: list[Any] = [None] * n_slots
            for slot, lookup in lookups.values():
                values[slot] = lookup.get(ts)
            stepper.step(ts, values)
            for ref in own:
                value = values[slots[ref]]
                if value is not None:
                    produced[ref].append(ts, value)
        return produced
