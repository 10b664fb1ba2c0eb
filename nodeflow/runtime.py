"""What both schedulers share: node instances, static inputs, and one timestamp's step.

:class:`Stepper` runs a set of nodes for one timestamp in topological order,
with the trigger rule of the whole framework: a node runs when every required
input has a packet at that timestamp (and, if it has only optional inputs, at
least one of them does; a node without forward inputs runs at every
timestamp). A back-edge input receives the latest packet its upstream emitted
at an earlier timestamp, or the edge's ``initial`` value before the first one;
a latest input the upstream's packet at this timestamp or, if none, its latest
earlier one (a required latest input without any value yet holds the node
back). Neither kind triggers a node.
Streaming runs the stepper over all nodes; batch mode runs it over feedback
loops, so both modes share one definition of what a node sees.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from nodeflow.errors import NodeFailed, UserError
from nodeflow.node import Node, RunContext
from nodeflow.profile import NodeStats, Profiler
from nodeflow.validate import CompiledGraph, Edge


def instantiate(graph: CompiledGraph, run: RunContext) -> dict[str, Node]:
    """Create (but do not open) one instance per node."""
    return {nid: cn.cls(nid, cn.params, None, run) for nid, cn in graph.nodes.items()}


class StaticStore:
    """Loads each static file once per run, shared by the nodes that name it."""

    def __init__(self) -> None:
        self._loaded: dict[tuple[int, str], Any] = {}

    def load(self, graph: CompiledGraph, node_id: str) -> dict[str, Any]:
        cn = graph.nodes[node_id]
        values: dict[str, Any] = {}
        for name, decl in cn.cls.static_inputs.items():
            path = cn.spec.static.get(name)
            if path is None:
                values[name] = None
                continue
            key = (id(decl.loader), str(path))
            if key not in self._loaded:
                try:
                    self._loaded[key] = decl.loader(path)
                except Exception as exc:
                    raise NodeFailed(node_id, cn.cls.type_name, None, UserError(
                        f"static input '{name}' could not be loaded from {path}: {exc}")) from exc
            values[name] = self._loaded[key]
        return values


def open_node(graph: CompiledGraph, instances: dict[str, Node], statics: StaticStore,
              node_id: str) -> None:
    """Load a node's static inputs and call its ``open()``, reporting failures by id."""
    node = instances[node_id]
    node.static = statics.load(graph, node_id)
    try:
        node.open()
    except NodeFailed:
        raise
    except Exception as exc:
        raise NodeFailed(node_id, node.type_name, None, exc) from exc


def close_nodes(instances: Iterable[Node], raise_first: bool) -> None:
    """Close every node (also after errors, so files are flushed).

    With ``raise_first``, the first node whose ``close()`` raised is reported
    as :class:`NodeFailed` once all are closed (a node may report a result of
    the whole run there, such as "no face in the clip"); otherwise close
    errors give way to the error already being handled.
    """
    failures: list[NodeFailed] = []
    for node in instances:
        try:
            node.close()
        except Exception as exc:
            failures.append(NodeFailed(node.id, node.type_name, None, exc, phase="closing"))
    if failures and raise_first:
        raise failures[0]


def slot_map(graph: CompiledGraph) -> dict[tuple[str, str], int]:
    """One slot index per output port of the graph."""
    slots: dict[tuple[str, str], int] = {}
    for nid, cn in graph.nodes.items():
        for port in cn.cls.output_ports:
            slots[(nid, port)] = len(slots)
    return slots


@dataclass
class _Plan:
    node: Node
    stats: NodeStats
    required: list[tuple[str, int]]
    optional: list[tuple[str, int]]
    back: list[tuple[str, int]]
    latest: list[tuple[str, int, int, bool]]
    outputs: dict[str, int]
    unconnected: list[str]
    unchecked: set[str] = field(default_factory=set)


def check_output(graph: CompiledGraph, node: Node, port: str, value: Any,
                 timestamp: int | None) -> None:
    """Raise NodeFailed if ``value`` does not fit the declared type of ``node.port``."""
    reason = graph.nodes[node.id].cls.output_ports[port].type.check(value)
    if reason:
        raise NodeFailed(node.id, node.type_name, timestamp,
                         TypeError(f"output '{port}' does not match its declared type: {reason}"))


class Stepper:
    """Runs ``node_ids`` (topologically ordered) for one timestamp over a slot list.

    Parameters
    ----------
    graph : CompiledGraph
    instances : dict of str to Node
    node_ids : list of str
        The nodes to run, in topological order of forward edges.
    slots : dict of (node, port) to int
        Where each output port's packet lives in the ``values`` list.
    profiler : Profiler
    strict : bool
        Check every packet against its port type (otherwise the first one per port).
    """

    def __init__(self, graph: CompiledGraph, instances: dict[str, Node], node_ids: list[str],
                 slots: dict[tuple[str, str], int], profiler: Profiler, strict: bool = False):
        self.graph = graph
        self.strict = strict
        self.back_edges: list[Edge] = []
        self._back_src: list[int] = []
        self.latest_edges: list[Edge] = []
        self._latest_src: list[int] = []
        self.plans: list[_Plan] = []
        for nid in node_ids:
            cn = graph.nodes[nid]
            node = instances[nid]
            required, optional, back, latest = [], [], [], []
            for port, edge in cn.inputs.items():
                if edge.latest:
                    slot = slots[(edge.src, edge.src_port)]
                    latest.append((port, slot, len(self.latest_edges),
                                   cn.cls.input_ports[port].optional))
                    self.latest_edges.append(edge)
                    self._latest_src.append(slot)
                elif edge.back_edge:
                    back.append((port, len(self.back_edges)))
                    self.back_edges.append(edge)
                    self._back_src.append(slots[(edge.src, edge.src_port)])
                elif cn.cls.input_ports[port].optional:
                    optional.append((port, slots[(edge.src, edge.src_port)]))
                else:
                    required.append((port, slots[(edge.src, edge.src_port)]))
            for port, decl in cn.cls.input_ports.items():
                if port not in cn.inputs and decl.optional:
                    optional.append((port, -1))
            outputs = {port: slots[(nid, port)] for port in cn.cls.output_ports}
            self.plans.append(_Plan(
                node, profiler.node(nid, cn.cls.type_name), required,
                [o for o in optional if o[1] >= 0], back, latest, outputs,
                [o[0] for o in optional if o[1] < 0], set(outputs),
            ))
        self.prev: list[Any] = []
        self.held: list[Any] = []
        self.reset()

    def reset(self) -> None:
        """Back edges and latest inputs deliver their initial values again."""
        self.prev = [e.initial for e in self.back_edges]
        self.held = [e.initial for e in self.latest_edges]

    def step(self, timestamp: int, values: list[Any]) -> None:
        """Run the nodes for ``timestamp``, reading and writing ``values`` in place."""
        clock = time.perf_counter_ns
        for plan in self.plans:
            kwargs: dict[str, Any] = {}
            runnable = True
            for name, slot in plan.required:
                value = values[slot]
                if value is None:
                    runnable = False
                    break
                kwargs[name] = value
            if not runnable:
                continue
            if plan.optional:
                present = bool(plan.required)
                for name, slot in plan.optional:
                    value = values[slot]
                    present = present or value is not None
                    kwargs[name] = value
                if not present:
                    continue
            for name, slot, index, optional in plan.latest:
                value = values[slot]
                if value is None:
                    value = self.held[index]
                    if value is None and not optional:
                        runnable = False
                        break
                kwargs[name] = value
            if not runnable:
                continue
            for name in plan.unconnected:
                kwargs[name] = None
            for name, index in plan.back:
                kwargs[name] = self.prev[index]
            node = plan.node
            t0 = clock()
            try:
                result = node.process(timestamp, **kwargs)
            except Exception as exc:
                raise NodeFailed(node.id, node.type_name, timestamp, exc) from exc
            plan.stats.add(clock() - t0)
            if result:
                self._store(plan, result, timestamp, values)
        for index, slot in enumerate(self._back_src):
            value = values[slot]
            if value is not None:
                self.prev[index] = value
        for index, slot in enumerate(self._latest_src):
            value = values[slot]
            if value is not None:
                self.held[index] = value

    def _store(self, plan: _Plan, result: Any, timestamp: int, values: list[Any]) -> None:
        node = plan.node
        if not isinstance(result, dict):
            raise NodeFailed(node.id, node.type_name, timestamp, TypeError(
                f"process() must return a dict of output ports or None, got {type(result).__name__}"))
        for port, value in result.items():
            slot = plan.outputs.get(port)
            if slot is None:
                raise NodeFailed(node.id, node.type_name, timestamp, KeyError(
                    f"process() returned an undeclared output '{port}'; outputs are "
                    f"{', '.join(plan.outputs) or 'none'}"))
            if value is not None and (self.strict or port in plan.unchecked):
                check_output(self.graph, node, port, value, timestamp)
                plan.unchecked.discard(port)
            values[slot] = value
