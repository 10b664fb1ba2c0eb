"""``nodeflow validate``: any YAML file the project reads, checked as what it is.

* a **graph**: compiled against the registry; required inputs without a value
  are reported as unset, not as errors (a parameter or static file that only
  holds such an input's placeholder is not checked until the value is given);
* a **subgraph** (it declares ``stream_inputs``): included by a stand-in graph
  whose source offers every stream input, so its nodes, ports and types are
  checked as an including graph would see them;
* a **sweep** (it has ``sweep:``): its base graph and every variant on every
  clip kind, with the variant's inputs and overrides.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nodeflow.errors import GraphInvalid, Problem
from nodeflow.node import Source
from nodeflow.ports import ANY, Output
from nodeflow.registry import REGISTRY, OverlayRegistry, Registry
from nodeflow.spec import load_spec
from nodeflow.sweep import load_sweep
from nodeflow.validate import compile_graph
from nodeflow.yamlio import load_yaml_file


@dataclass
class Checked:
    """What ``validate`` found: the kind of file and one line per fact."""

    kind: str
    lines: list[str] = field(default_factory=list)


def check_file(path: Path, inputs: dict[str, Any] | None = None, overrides: list[str] | None = None,
               allow_any_include: bool = False, registry: Registry = REGISTRY) -> Checked:
    """Check a graph, subgraph or sweep file; raise :class:`GraphInvalid` listing every problem."""
    doc, problems = load_yaml_file(path)
    if problems:
        raise GraphInvalid(problems)
    if isinstance(doc, dict) and "sweep" in doc:
        return _check_sweep(path, registry)
    if isinstance(doc, dict) and doc.get("stream_inputs"):
        return _check_subgraph(path, list(doc["stream_inputs"]), registry)
    return _check_graph(path, inputs, overrides, allow_any_include, registry)


def _check_graph(path: Path, inputs: dict[str, Any] | None, overrides: list[str] | None,
                 allow_any_include: bool, registry: Registry) -> Checked:
    spec = load_spec(path, inputs, overrides, require_inputs=False, allow_any_include=allow_any_include)
    unset = spec.unset_inputs()
    try:
        graph = compile_graph(spec, registry)
        summary = (f"ok ({len(graph.nodes)} nodes, {len(graph.edges)} edges, {len(graph.sources)} "
                   f"source{'s' if len(graph.sources) != 1 else ''})")
    except GraphInvalid as exc:
        kept = [p for p in exc.problems if not _placeholder_only(p, spec, unset)]
        if kept:
            raise GraphInvalid(kept) from None
        summary = f"ok ({len(spec.nodes)} nodes; parameters that take unset inputs not checked)"
    lines = [summary]
    if unset:
        lines.append("inputs not set (required to run): " + ", ".join(sorted(unset.values())))
    return Checked("graph", lines)


def _placeholder_only(problem: Problem, spec: Any, unset: dict[str, str]) -> bool:
    """Whether ``problem`` is about a parameter or static file that only holds an unset input."""
    node = spec.nodes.get(problem.node or "")
    if node is None or not problem.field:
        return False
    name = problem.field.split("'")[1] if "'" in problem.field else problem.field
    value = node.params.get(name, node.static.get(name))
    return isinstance(value, str) and value in unset


def _check_subgraph(path: Path, stream_inputs: list[str], registry: Registry) -> Checked:
    ports = {name: Output(ANY, description="a stream input of the subgraph") for name in stream_inputs}
    stand_in = type("SubgraphInputs", (Source,), {**ports, "type_name": "SubgraphInputs",
                                                   "__doc__": "Offers a subgraph's stream inputs."})
    overlay = OverlayRegistry(registry, {stand_in.type_name: stand_in})
    wiring = ", ".join(f"{name}: stand_in.{name}" for name in stream_inputs)
    with tempfile.TemporaryDirectory() as tmp:
        wrapper = Path(tmp) / "validate_subgraph.yaml"
        wrapper.write_text(f"nodes:\n  stand_in: {{type: SubgraphInputs}}\n  sub:\n"
                           f"    include: {str(path.resolve())!r}\n    inputs: {{{wiring}}}\n")
        graph = compile_graph(load_spec(wrapper, None, None, require_inputs=False,
                                        allow_any_include=True), overlay)
    return Checked("subgraph", [f"ok as a subgraph ({len(graph.nodes) - 1} nodes; stream inputs "
                                f"{', '.join(stream_inputs)})"])


def _check_sweep(path: Path, registry: Registry) -> Checked:
    sweep = load_sweep(path)
    tasks = sweep.tasks(Path(tempfile.gettempdir()) / "validate", None)
    seen: set[tuple] = set()
    problems: list[Problem] = []
    for task in tasks:
        key = (task.graph, task.overrides, tuple(sorted(task.inputs)))
        if key in seen:
            continue
        seen.add(key)
        try:
            compile_graph(load_spec(task.graph, task.inputs, list(task.overrides), require_inputs=False),
                          registry)
        except GraphInvalid as exc:
            where = f"variant '{task.labels['variant']}' on clip '{task.labels['clip']}'"
            problems += [Problem(p.location, f"{where}: {p.message}", p.node, p.field, p.hint)
                         for p in exc.problems]
    if problems:
        raise GraphInvalid(problems)
    lines = [f"ok as a sweep: {len(sweep.variants())} variants on {len(sweep.clips())} clips "
             f"({len(seen)} distinct graphs checked)"]
    if sweep.skipped:
        lines.append("clips skipped (their data is missing): " + ", ".join(sorted(sweep.skipped)))
    return Checked("sweep", lines)


