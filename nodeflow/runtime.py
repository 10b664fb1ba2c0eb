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
from collections.abc import Iterable, Sequence
from typing import Any

from nodeflow.errors import NodeFailed, UserError
from nodeflow.node import Node, RunContext
from nodeflow.profile import NodeStats, Profiler
from nodeflow.signals import finalising
from nodeflow.validate import CompiledGraph


def instantiate(graph: CompiledGraph, run: RunContext) -> dict[str, Node]:
    """Create (but do not open) one instance per node, each with its own view of ``run``."""
    return {nid: cn.cls(nid, cn.params, None, run.for_node(nid)) for nid, cn in graph.nodes.items()}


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

    A node whose ``close()`` raised is marked failed in its run context (its
    files are discarded at commit). With ``raise_first``, the first such
    node is reported as :class:`NodeFailed` once all are closed (a node may
    report a result of the whole run there, such as "no face in the clip");
    otherwise close errors give way to the error already being handled.
    """
    failures: list[NodeFailed] = []
    for node in instances:
        try:
            node.close()
        except Exception as exc:
            node.run.mark_failed(node.id, f"{type(exc).__name__}: {exc}")
            failures.append(NodeFailed(node.id, node.type_name, None, exc, phase="closing"))
    if failures and raise_first:
        raise failures[0]


def shut_down(run: RunContext, opened: list[Node], error: BaseException | None,
              started: bool = True) -> None:
    """Close the opened nodes and commit the run's files, with signals held off.

    ``error`` is what ended the run early (None when it finished): a failed
    node's files are discarded, and close errors give way to it. ``started``:
    whether the run got through a timestamp; a run that failed before (a
    missing video, a node that cannot open) leaves no file but its manifest —
    its writers would hold headers only.
    """
    with finalising():
        if isinstance(error, NodeFailed):
            run.mark_failed(error.node_id, str(error.cause))
        try:
            close_nodes(opened, raise_first=error is None)
        finally:
            run.commit(None if started or error is None else "the run failed before its first frame")


def slot_map(graph: CompiledGraph) -> dict[tuple[str, str], int]:
    """One slot index per output port of the graph."""
    slots: dict[tuple[str, str], int] = {}
    for nid, cn in graph.nodes.items():
        for port in cn.cls.output_ports:
            slots[(nid, port)] = len(slots)
    return slots


class InputRule:
    """The framework's one trigger rule for one node, with its latest and back-edge state.

    Both schedulers ask it, per timestamp, whether the node runs and with
    which inputs (see the module docstring for the rule). ``values`` is the
    run's slot list at that timestamp (``None`` where a port emitted nothing).

    Parameters
    ----------
    graph : CompiledGraph
    node_id : str
    slots : dict of (node, port) to int
        Where each output port's packet lives in the slot list.
    """

    def __init__(self, graph: CompiledGraph, node_id: str, slots: dict[tuple[str, str], int]):
        cn = graph.nodes[node_id]
        self.required: list[tuple[str, int]] = []
        self.optional: list[tuple[str, int]] = []
        self.latest: list[tuple[str, int, bool]] = []
        self.back: list[tuple[str, int]] = []
        self._latest_initial: list[Any] = []
        self._back_initial: list[Any] = []
        for port, edge in cn.inputs.items():
            slot = slots[(edge.src, edge.src_port)]
            if edge.latest:
                self.latest.append((port, slot, cn.cls.input_ports[port].optional))
                self._latest_initial.append(edge.initial)
            elif edge.back_edge:
                self.back.append((port, slot))
                self._back_initial.append(edge.initial)
            elif cn.cls.input_ports[port].optional:
                self.optional.append((port, slot))
            else:
                self.required.append((port, slot))
        self.unconnected = [port for port, decl in cn.cls.input_ports.items()
                            if port not in cn.inputs and decl.optional]
        self.held: list[Any] = []
        self.prev: list[Any] = []
        self.reset()

    def reset(self) -> None:
        """Back edges and latest inputs deliver their initial values again."""
        self.held = list(self._latest_initial)
        self.prev = list(self._back_initial)

    def inputs_at(self, values: Sequence[Any]) -> dict[str, Any] | None:
        """The node's inputs at this timestamp, or None if it does not run."""
        kwargs: dict[str, Any] = {}
        for name, slot in self.required:
            value = values[slot]
            if value is None:
                return None
            kwargs[name] = value
        if self.optional:
            present = bool(self.required)
            for name, slot in self.optional:
                value = values[slot]
                present = present or value is not None
                kwargs[name] = value
            if not present:
                return None
        for index, (name, slot, optional) in enumerate(self.latest):
            value = values[slot]
            if value is None:
                value = self.held[index]
                if value is None and not optional:
                    return None
            kwargs[name] = value
        for name in self.unconnected:
            kwargs[name] = None
        for index, (name, _) in enumerate(self.back):
            kwargs[name] = self.prev[index]
        return kwargs

    def advance(self, values: Sequence[Any]) -> None:
        """Remember this timestamp's packets for latest inputs and back edges."""
        for index, (_, slot, _) in enumerate(self.latest):
            if values[slot] is not None:
                self.held[index] = values[slot]
        for index, (_, slot) in enumerate(self.back):
            if values[slot] is not None:
                self.prev[index] = values[slot]


class OutputCheck:
    """The framework's one check of what a node emits, for both schedulers.

    Every emitted value is checked against its port's declared type the first
    time the port emits (every time with ``strict``).

    Parameters
    ----------
    graph : CompiledGraph
    node : Node
    strict : bool
    what : str
        The method that produced the values, for messages.
    """

    def __init__(self, graph: CompiledGraph, node: Node, strict: bool, what: str = "process()"):
        self.node = node
        self.ports = graph.nodes[node.id].cls.output_ports
        self.strict = strict
        self.what = what
        self.unchecked = set(self.ports)

    def fail(self, timestamp: int | None, exc: Exception) -> NodeFailed:
        return NodeFailed(self.node.id, self.node.type_name, timestamp, exc)

    def result(self, result: Any, timestamp: int) -> dict[str, Any]:
        """``result`` of one timestamp as ``{port: value}``, checked (None → empty)."""
        if result is None:
            return {}
        if not isinstance(result, dict):
            raise self.fail(timestamp, TypeError(
                f"{self.what} must return a dict of output ports or None, "
                f"got {type(result).__name__}"))
        for port, value in result.items():
            self.value(port, value, timestamp)
        return result

    def value(self, port: str, value: Any, timestamp: int) -> None:
        """Check one emitted value of ``port``."""
        decl = self.ports.get(port)
        if decl is None:
            raise self.fail(timestamp, KeyError(
                f"{self.what} returned an undeclared output '{port}'; outputs are "
                f"{', '.join(self.ports) or 'none'}"))
        if value is not None and (self.strict or port in self.unchecked):
            reason = decl.type.check(value)
            if reason:
                raise self.fail(timestamp, TypeError(
                    f"output '{port}' does not match its declared type: {reason}"))
            self.unchecked.discard(port)


class SourceCheck:
    """Checks a source's packets: ``(timestamp, {port: value})`` pairs, timestamps increasing."""

    def __init__(self, graph: CompiledGraph, node: Node, strict: bool):
        self.outputs = OutputCheck(graph, node, strict, what="packets()")
        self.last: int | None = None

    def packet(self, item: Any) -> tuple[int, dict[str, Any]]:
        """The checked packet as ``(timestamp, {port: value})``."""
        fail = self.outputs.fail
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], dict)):
            raise fail(self.last, TypeError("packets() must yield (timestamp, {port: value}) pairs"))
        try:
            ts = int(item[0])
        except (TypeError, ValueError) as exc:
            raise fail(self.last, TypeError(f"timestamp {item[0]!r} is not an integer")) from exc
        if self.last is not None and ts <= self.last:
            raise fail(ts, ValueError(
                f"timestamp {ts} came after {self.last}; a source's timestamps must increase"))
        self.last = ts
        return ts, self.outputs.result(item[1], ts)


def call_process(node: Node, kwargs: dict[str, Any], timestamp: int, check: OutputCheck,
                 stats: NodeStats) -> dict[str, Any]:
    """``node.process`` at ``timestamp``: timed into ``stats``, failures named, outputs checked."""
    t0 = time.perf_counter_ns()
    try:
        result = node.process(timestamp, **kwargs)
    except Exception as exc:
        raise NodeFailed(node.id, node.type_name, timestamp, exc) from exc
    stats.add(time.perf_counter_ns() - t0)
    return check.result(result, timestamp)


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
        self.plans: list[tuple[Node, InputRule, OutputCheck, NodeStats, dict[str, int]]] = []
        for nid in node_ids:
            node = instances[nid]
            outputs = {port: slots[(nid, port)] for port in graph.nodes[nid].cls.output_ports}
            self.plans.append((node, InputRule(graph, nid, slots), OutputCheck(graph, node, strict),
                               profiler.node(nid, node.type_name), outputs))

    def reset(self) -> None:
        """Back edges and latest inputs deliver their initial values again."""
        for _, rule, _, _, _ in self.plans:
            rule.reset()

    def step(self, timestamp: int, values: list[Any]) -> None:
        """Run the nodes for ``timestamp``, reading and writing ``values`` in place."""
        for node, rule, check, stats, outputs in self.plans:
            kwargs = rule.inputs_at(values)
            if kwargs is None:
                continue
            for port, value in call_process(node, kwargs, timestamp, check, stats).items():
                values[outputs[port]] = value
        for _, rule, _, _, _ in self.plans:
            rule.advance(values)
