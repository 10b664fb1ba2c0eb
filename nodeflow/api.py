"""Running a graph from Python: outputs in memory, files only when asked.

>>> import nodeflow
>>> result = nodeflow.run("demo", inputs={"frames": 30}, outputs=["vertices", "mesh"])  # doctest: +SKIP
>>> result.array("vertices").shape                                                   # doctest: +SKIP
(30, 266, 2)

Without ``out_dir`` the graph is cut down to the nodes the requested outputs
depend on, so writers do not run and nothing is written. ``sources``
replaces a source node by any Python iterable: each item is one timestamp's
packet — a ``{port: value}`` dict, or a bare value for the node's first
port — checked against the ports the graph declares for that node.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from nodeflow.batch import BatchRunner
from nodeflow.errors import GraphInvalid, Location, Problem
from nodeflow.node import Node, RunContext, Source
from nodeflow.ports import Output
from nodeflow.profile import Profiler
from nodeflow.registry import REGISTRY, OverlayRegistry, Registry
from nodeflow.runs import run_graph
from nodeflow.spec import SHIPPED_GRAPHS, load_spec
from nodeflow.stream import StreamRunner
from nodeflow.validate import CompiledGraph, compile_graph


class IterableSource(Source):
    """A source whose packets come from a Python iterable (see :func:`run`); not cacheable.

    :func:`fed_type` derives one per replaced node with that node's output
    ports and its items, so the graph is checked as written and runs as any
    other.
    """

    cacheable = False
    items: Iterable[Any] = ()

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        first = next(iter(self.output_ports))
        for index, item in enumerate(self.items):
            yield index, item if isinstance(item, dict) else {first: item}

    def length(self) -> int | None:
        return len(self.items) if hasattr(self.items, "__len__") else None


def fed_type(original: type[Node], items: Iterable[Any]) -> type[IterableSource]:
    """An :class:`IterableSource` with the output ports of ``original``, yielding ``items``."""
    ports = {name: Output(port.type, description=port.description)
             for name, port in original.output_ports.items()}
    return type(f"Fed{original.__name__}", (IterableSource,),
                {**ports, "items": items, "type_name": f"{original.type_name} (fed from Python)",
                 "__doc__": f"{original.type_name}'s packets, fed from a Python iterable."})


@dataclass
class RunResult:
    """What :func:`run` returns: every requested output's packets, the report, the files written.

    Attributes
    ----------
    timestamps : list of int
        Every timestamp of the run.
    packets : dict of str to dict of int to Any
        Per output, its packets by timestamp (an output may skip timestamps:
        a capture's vertices on frames without a face).
    report : list of str
        The lines nodes reported (accuracy, warnings).
    written : list of Path
        Files written (only with ``out_dir``).
    """

    timestamps: list[int] = field(default_factory=list)
    packets: dict[str, dict[int, Any]] = field(default_factory=dict)
    report: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)

    def add(self, timestamp: int, outputs: dict[str, Any]) -> None:
        """Record one timestamp's graph outputs (those requested)."""
        self.timestamps.append(timestamp)
        for name, got in self.packets.items():
            if name in outputs:
                got[timestamp] = outputs[name]

    def add_streams(self, streams: dict[str, Any]) -> None:
        """Record a batch run's output streams (those requested)."""
        stamps: set[int] = set()
        for name, got in self.packets.items():
            stream = streams[name]
            got.update(zip(stream.timestamps, stream.values, strict=True))
            stamps.update(stream.timestamps)
        self.timestamps = sorted(stamps)

    def values(self, name: str) -> list[Any]:
        """The packets of output ``name`` in timestamp order (timestamps without one skipped)."""
        return [self.packets[self._known(name)][t] for t in sorted(self.packets[name])]

    def array(self, name: str, fill: float = np.nan) -> np.ndarray:
        """Output ``name`` stacked over every timestamp (T, ...): ``fill`` where it had no packet."""
        got = self.packets[self._known(name)]
        if not got:
            raise ValueError(f"output '{name}' has no packet to stack")
        first = np.asarray(next(iter(got.values())))
        out = np.full((len(self.timestamps), *first.shape), fill,
                      np.result_type(first.dtype, np.asarray(fill).dtype))
        for i, t in enumerate(self.timestamps):
            if t in got:
                out[i] = got[t]
        return out

    def last(self, name: str) -> Any:
        """The last packet of output ``name`` (e.g. a mesh emitted once)."""
        got = self.packets[self._known(name)]
        return got[max(got)] if got else None

    def _known(self, name: str) -> str:
        if name not in self.packets:
            raise KeyError(f"no output '{name}' (outputs: {', '.join(self.packets) or 'none'})")
        return name


def graph_path(graph: str | Path) -> Path:
    """A graph file, or a shipped graph by name (``"demo"``, ``"capture2d"``, ``"ablations/real"``)."""
    path = Path(graph)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    shipped = SHIPPED_GRAPHS / f"{graph}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(str(p.relative_to(SHIPPED_GRAPHS).with_suffix("")) for p in SHIPPED_GRAPHS.rglob("*.yaml"))
    raise GraphInvalid([Problem(Location(str(graph)), "no such graph file or shipped graph",
                                hint="shipped graphs: " + ", ".join(names))])


def run(graph: str | Path, inputs: dict[str, Any] | None = None, set: list[str] | None = None,
        outputs: list[str] | None = None, *, sources: dict[str, Iterable[Any]] | None = None,
        out_dir: str | Path | None = None, mode: str = "stream", replace: bool = False,
        registry: Registry = REGISTRY) -> RunResult:
    """Run a graph and return its outputs in memory.

    Parameters
    ----------
    graph : str or Path
        A graph file or a shipped graph's name.
    inputs : dict, optional
        Graph inputs (``-i``); an input only a replaced source needs may be left out.
    set : list of str, optional
        Overrides (``-s node.param=value``).
    outputs : list of str, optional
        The graph outputs to collect (default: all of them).
    sources : dict of str to iterable, optional
        Source nodes to feed from Python (see the module docstring); e.g.
        ``{"src": nodeflow_capture.types.frames(video_array)}``.
    out_dir : str or Path, optional
        Run every node (writers included) into this folder, with its manifest;
        without it nothing is written.
    mode : {"stream", "batch"}
    replace : bool
        Replace an earlier run in ``out_dir``.

    Raises
    ------
    GraphInvalid
        The graph, an input, an override or an output name is wrong.
    NodeFailed
        A node failed (its id, type and timestamp in the message).
    """
    sources = dict(sources or {})
    spec = load_spec(graph_path(graph), inputs, set, out_dir, require_inputs=not sources)
    registry = _feed_types(spec, sources, registry)
    compiled = compile_graph(spec, registry)
    wanted = list(outputs) if outputs is not None else list(compiled.outputs)
    unknown = [name for name in wanted if name not in compiled.outputs]
    problems = [Problem(Location(spec.file), f"no graph output '{name}'",
                        hint="outputs: " + ", ".join(compiled.outputs)) for name in unknown]
    if problems:
        raise GraphInvalid(problems)
    if out_dir is None:
        compiled = _cut_to(spec, compiled, wanted, registry)
    _check_unset_inputs(spec, compiled, {*sources})
    if out_dir is None:
        return _in_memory(compiled, wanted, mode)
    result = RunResult(packets={name: {} for name in wanted})
    outcome = run_graph(compiled, out_dir, mode, progress=False, replace=replace,
                        on_outputs=lambda ts, outs: result.add(ts, outs))
    if outcome.exception is not None:
        raise outcome.exception
    if outcome.batch is not None:
        result.add_streams(outcome.batch.outputs)
    result.report, result.written = outcome.report, outcome.written
    return result


def _in_memory(graph: CompiledGraph, wanted: list[str], mode: str) -> RunResult:
    """Run without a folder: no files, no manifest; outputs collected."""
    run_context = RunContext(None, mode)
    result = RunResult(packets={name: {} for name in wanted}, report=run_context.report)
    if mode == "stream":
        for ts, outs in StreamRunner(graph, run_context, Profiler("stream")).run():
            result.add(ts, outs)
    else:
        result.add_streams(BatchRunner(graph, run_context, Profiler("batch")).run().outputs)
    return result


def _feed_types(spec: Any, sources: dict[str, Iterable[Any]], registry: Registry) -> Registry:
    """Give each fed source node a fed type with its ports (and no params)."""
    if not sources:
        return registry
    extra: dict[str, type[Node]] = {}
    problems = []
    for nid in sources:
        node = spec.nodes.get(nid)
        original = registry.get(node.type) if node is not None else None
        if original is None or not original.is_source:
            names = [n for n, s in spec.nodes.items()
                     if (c := registry.get(s.type)) is not None and c.is_source]
            problems.append(Problem(Location(spec.file), f"'{nid}' in sources is not a source node of "
                                    "the graph", hint="sources: " + ", ".join(names)))
            continue
        fed = fed_type(original, sources[nid])
        extra[fed.type_name] = fed
        node.type, node.params = fed.type_name, {}
    if problems:
        raise GraphInvalid(problems)
    return OverlayRegistry(registry, extra)


def _cut_to(spec: Any, graph: CompiledGraph, wanted: list[str], registry: Registry) -> CompiledGraph:
    """The graph reduced to the nodes ``wanted`` outputs depend on (back edges included)."""
    keep: set[str] = set()
    for name in wanted:
        node = graph.outputs[name][0]
        keep |= {node} | nx.ancestors(graph.full, node)
    spec.nodes = {nid: s for nid, s in spec.nodes.items() if nid in keep}
    spec.outputs = {name: ref for name, ref in spec.outputs.items() if name in wanted}
    return compile_graph(spec, registry)


def _check_unset_inputs(spec: Any, graph: CompiledGraph, replaced: set[str]) -> None:
    """Required inputs left unset (allowed for replaced sources) must not reach another node."""
    unset = spec.unset_inputs()
    if not unset:
        return
    problems = []
    for nid, cn in graph.nodes.items():
        if nid in replaced:
            continue
        for key, value in cn.spec.params.items():
            if isinstance(value, str) and value in unset:
                problems.append(Problem(cn.spec.location, f"input '{unset[value]}' is required "
                                        f"(node '{nid}' param '{key}' uses it)", node=nid))
    if problems:
        raise GraphInvalid(problems)
