"""Checking a flattened graph against the node registry and compiling it.

Every problem is collected (unknown types, params, ports, type mismatches,
missing inputs, missing static files, cycles without a back edge) and
reported together with file:line and a suggestion; only a graph without
problems becomes a :class:`CompiledGraph` that the schedulers run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import networkx as nx
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from nodeflow.errors import GraphInvalid, Location, Problem, suggest
from nodeflow.node import Node
from nodeflow.ports import Array, PortType
from nodeflow.registry import REGISTRY, Registry
from nodeflow.spec import GraphSpec, NodeSpec, Ref, _listing


class FlowSpec(BaseModel):
    """Flow limiter of a source: how many timestamps may be in the graph at once.

    ``block`` makes the source wait (backpressure, nothing lost: files);
    ``drop_oldest`` / ``drop_newest`` discard a queued or the arriving packet
    so that latency stays bounded (live cameras).
    """

    model_config = ConfigDict(extra="forbid")
    max_in_flight: int = Field(2, ge=1, le=1024, description="packets queued or being processed")
    policy: Literal["block", "drop_oldest", "drop_newest"] = Field(
        "block", description="what a full queue does with the next packet"
    )


@dataclass
class Edge:
    """A connection from an output port to an input port."""

    src: str
    src_port: str
    dst: str
    dst_port: str
    back_edge: bool = False
    initial: Any = None
    latest: bool = False


@dataclass
class CompiledNode:
    """A node checked against its type: class, validated params, static paths."""

    id: str
    cls: type[Node]
    params: BaseModel
    spec: NodeSpec
    flow: FlowSpec | None = None
    inputs: dict[str, Edge] = field(default_factory=dict)


@dataclass
class CompiledGraph:
    """A valid graph, ready to run.

    Attributes
    ----------
    spec : GraphSpec
        What it was compiled from (for the manifest).
    nodes : dict of str to CompiledNode
        In a topological order of the forward edges.
    edges : list of Edge
        Forward and back edges.
    dag : networkx.DiGraph
        Forward edges only (acyclic).
    full : networkx.DiGraph
        Forward and back edges (its strongly connected components are the
        feedback loops batch mode runs timestamp by timestamp).
    outputs : dict of str to (node, port)
        The graph-level outputs.
    """

    spec: GraphSpec
    nodes: dict[str, CompiledNode]
    edges: list[Edge]
    dag: nx.DiGraph
    full: nx.DiGraph
    outputs: dict[str, tuple[str, str]]

    @property
    def sources(self) -> list[str]:
        return [nid for nid, n in self.nodes.items() if n.cls.is_source]


def _param_problems(spec: NodeSpec, cls: type[Node]) -> tuple[BaseModel | None, list[Problem]]:
    problems = []
    fields = cls.Params.model_fields
    known = set(fields) | {f.alias for f in fields.values() if f.alias}
    for name in spec.params:
        if name not in known:
            problems.append(Problem(
                spec.param_locations.get(name, spec.location), "unknown parameter",
                node=spec.id, field=f"param '{name}'",
                hint=suggest(name, known) or _listing("parameters", known),
            ))
    try:
        params = cls.Params.model_validate(
            {k: v for k, v in spec.params.items() if k in known and k not in spec.unresolved})
    except ValidationError as exc:
        for err in exc.errors():
            name = str(err["loc"][0]) if err["loc"] else ""
            if name in spec.unresolved:
                continue
            path = ".".join(str(x) for x in err["loc"])
            given = f", got {err['input']!r}" if err.get("type") != "missing" else ""
            problems.append(Problem(
                spec.param_locations.get(name, spec.location), f"{err['msg']}{given}",
                node=spec.id, field=f"param '{path}'",
            ))
        return None, problems
    if spec.unresolved:
        return None, problems
    return params, problems


def _initial_value(ref: Ref, port_type: PortType) -> tuple[Any, str | None]:
    value = ref.initial
    if value is None:
        return None, None
    if isinstance(port_type, Array) and not isinstance(value, np.ndarray):
        try:
            value = np.asarray(value, dtype=port_type.dtype)
        except (TypeError, ValueError) as exc:
            return None, f"initial value is not an array: {exc}"
    reason = port_type.check(value)
    return value, (f"initial value does not fit the port: {reason}" if reason else None)


def compile_graph(spec: GraphSpec, registry: Registry = REGISTRY) -> CompiledGraph:
    """Check ``spec`` against ``registry``; raise :class:`GraphInvalid` listing every problem."""
    problems: list[Problem] = list(spec.problems)
    classes: dict[str, type[Node]] = {}
    nodes: dict[str, CompiledNode] = {}
    for node_id, ns in spec.nodes.items():
        if not ns.type:
            continue
        cls = registry.get(ns.type)
        if cls is None:
            names = registry.names()
            problems.append(Problem(ns.type_location or ns.location, f"unknown node type '{ns.type}'",
                                    node=node_id, hint=suggest(ns.type, names)
                                    or "`nodeflow nodes` lists the registered types"))
            continue
        classes[node_id] = cls
        params, param_problems = _param_problems(ns, cls)
        problems.extend(param_problems)
        flow = None
        if ns.flow is not None:
            if not cls.is_source:
                problems.append(Problem(ns.flow_location or ns.location,
                                        "'flow' applies to source nodes only", node=node_id))
            else:
                try:
                    flow = FlowSpec.model_validate(ns.flow)
                except ValidationError as exc:
                    for err in exc.errors():
                        path = ".".join(str(x) for x in err["loc"])
                        problems.append(Problem(ns.flow_location or ns.location, err["msg"],
                                                node=node_id, field=f"flow '{path}'"))
        for name, decl in cls.static_inputs.items():
            if name not in ns.static and not decl.optional:
                problems.append(Problem(ns.location, "missing static input", node=node_id,
                                        field=f"static '{name}'",
                                        hint=decl.description or None))
        for name, value in ns.static.items():
            loc = ns.static_locations[name]
            if name not in cls.static_inputs:
                problems.append(Problem(loc, "unknown static input", node=node_id,
                                        field=f"static '{name}'",
                                        hint=suggest(name, cls.static_inputs)
                                        or _listing("static inputs", cls.static_inputs)))
            elif not isinstance(value, str) or not Path(value).is_file():
                problems.append(Problem(loc, f"file not found: {value}", node=node_id,
                                        field=f"static '{name}'"))
        if params is not None:
            nodes[node_id] = CompiledNode(node_id, cls, params, ns, flow)

    edges: list[Edge] = []

    def check_ref(ref: Ref, owner: str | None, what: str) -> tuple[str, str] | None:
        up = classes.get(ref.node)
        if up is None:
            if ref.node in spec.includes:
                outs = spec.includes[ref.node]
                problems.append(Problem(ref.location, f"included graph '{ref.node}' has no output "
                                        f"'{ref.port}'", node=owner, field=what,
                                        hint=suggest(ref.port, outs) or _listing("outputs", outs)))
            elif ref.node not in spec.nodes:
                known = list(spec.nodes) + list(spec.includes)
                problems.append(Problem(ref.location, f"no node '{ref.node}'", node=owner,
                                        field=what, hint=suggest(ref.node, known)
                                        or _listing("nodes", known)))
            return None
        if ref.port not in up.output_ports:
            problems.append(Problem(ref.location, f"node '{ref.node}' ({up.type_name}) has no output "
                                    f"'{ref.port}'", node=owner, field=what,
                                    hint=suggest(ref.port, up.output_ports)
                                    or _listing("outputs", up.output_ports)))
            return None
        return ref.node, ref.port

    for node_id, ns in spec.nodes.items():
        cls = classes.get(node_id)
        if cls is None:
            continue
        for port, ref in ns.inputs.items():
            what = f"input '{port}'"
            if port not in cls.input_ports:
                problems.append(Problem(ref.location, f"{cls.type_name} has no input '{port}'",
                                        node=node_id, hint=suggest(port, cls.input_ports)
                                        or _listing("inputs", cls.input_ports)))
                continue
            target = check_ref(ref, node_id, what)
            if target is None:
                continue
            out_type = classes[ref.node].output_ports[ref.port].type
            in_type = cls.input_ports[port].type
            reason = out_type.mismatch(in_type)
            if reason:
                problems.append(Problem(ref.location, f"port types do not match: {ref.node}.{ref.port} "
                                        f"is {out_type.describe()}, {port} wants {in_type.describe()}: "
                                        f"{reason}", node=node_id, field=what))
                continue
            initial, reason = _initial_value(ref, in_type)
            if reason:
                problems.append(Problem(ref.location, reason, node=node_id, field=what))
            if ref.initial is not None and not (ref.back_edge or ref.latest):
                problems.append(Problem(ref.location, "'initial' applies to back edges and latest "
                                        "inputs only", node=node_id, field=what,
                                        hint="add back_edge: true or latest: true"))
            edge = Edge(ref.node, ref.port, node_id, port, ref.back_edge, initial, ref.latest)
            edges.append(edge)
            if node_id in nodes:
                nodes[node_id].inputs[port] = edge
        for port, decl in cls.input_ports.items():
            if port not in ns.inputs and not decl.optional:
                problems.append(Problem(ns.location, f"missing required input '{port}' "
                                        f"({decl.type.describe()})", node=node_id,
                                        hint=decl.description or None))

    outputs: dict[str, tuple[str, str]] = {}
    for name, ref in spec.outputs.items():
        target = check_ref(ref, None, f"output '{name}'")
        if target is not None:
            outputs[name] = target

    dag = nx.DiGraph()
    full = nx.DiGraph()
    dag.add_nodes_from(spec.nodes)
    full.add_nodes_from(spec.nodes)
    for e in edges:
        full.add_edge(e.src, e.dst)
        if not e.back_edge:
            dag.add_edge(e.src, e.dst)
    position = {nid: i for i, nid in enumerate(spec.nodes)}
    for cycle in list(nx.simple_cycles(dag))[:3]:
        start = min(range(len(cycle)), key=lambda i: position[cycle[i]])
        cycle = cycle[start:] + cycle[:start]
        ring = " -> ".join([*cycle, cycle[0]])
        first = next(e for e in edges if e.src == cycle[-1] and e.dst == cycle[0] and not e.back_edge)
        loc = spec.nodes[first.dst].inputs[first.dst_port].location
        problems.append(Problem(loc, f"cycle without a back edge: {ring}", node=first.dst,
                                field=f"input '{first.dst_port}'",
                                hint=f"feed the previous timestamp instead: {first.src}."
                                f"{first.src_port}@prev"))
    all_typed = len(classes) == len(spec.nodes)
    if spec.nodes and all_typed and not any(c.is_source for c in classes.values()):
        problems.append(Problem(Location(spec.file), "the graph has no source node",
                                hint="a source (a video, a camera, a generator) produces the packets"))
    if problems:
        raise GraphInvalid(problems)
    order = list(nx.lexicographical_topological_sort(dag))
    return CompiledGraph(spec, {nid: nodes[nid] for nid in order}, edges, dag, full, outputs)
