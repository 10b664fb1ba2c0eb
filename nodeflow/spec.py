"""Reading graph files: sections, ``${var}`` substitution, includes, overrides.

A graph file (YAML)::

    name: example
    description: what the graph does
    inputs:                      # run-time values: -i name=value, used as ${name}
      frames: {default: 100, description: number of frames}
    vars: {gain: 2.0}            # constants, also ${name}
    stream_inputs: [signal]      # only in a graph included by another one
    nodes:
      src:
        type: Counter
        params: {count: "${frames}"}
        flow: {max_in_flight: 2, policy: drop_oldest}   # sources only
      acc:
        type: Add
        inputs:
          a: src.value
          b: acc.out@prev        # back edge: the previous timestamp's packet
      sub:
        include: other.yaml      # a subgraph; its nodes become sub/<id>
        with: {gain: 3}          # its inputs
        inputs: {signal: src.value}
    outputs:
      total: acc.out

This module turns such a file (plus ``-i`` values and ``-s`` overrides) into
a flat :class:`GraphSpec` whose node ids are unique across includes, and
collects every problem it meets instead of stopping at the first. Checking
the spec against the node registry is :mod:`nodeflow.validate`'s job.
"""

from __future__ import annotations

import copy
import importlib.util
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nodeflow.errors import Location, Problem, suggest
from nodeflow.yamlio import LineDict, load_yaml_file, parse_scalar

TOP_KEYS = ("name", "description", "inputs", "vars", "stream_inputs", "nodes", "outputs")
NODE_KEYS = ("type", "params", "inputs", "static", "flow", "description")
INCLUDE_KEYS = ("include", "with", "inputs", "description")


def _shipped_graphs() -> Path:
    """The shipped graphs: the package ``nodeflow.graphs`` (the repository's ``graphs/``)."""
    spec = importlib.util.find_spec("nodeflow.graphs")
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations))).resolve()
    return Path(__file__).resolve().parents[1] / "graphs"


SHIPPED_GRAPHS = _shipped_graphs()
INPUT_DECL_KEYS = ("default", "description", "required")
REF_KEYS = ("from", "back_edge", "latest", "initial")
STREAM_INPUTS_NODE = "inputs"
CLI = "<command line>"

_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")
_REF = re.compile(
    r"^(?P<node>[A-Za-z_][A-Za-z0-9_/-]*)\.(?P<port>[A-Za-z_][A-Za-z0-9_]*)(?P<mode>@prev|@latest)?$"
)
_VAR = re.compile(r"\$\{([^}]*)\}")


@dataclass
class Ref:
    """A reference to an output port, as written in an ``inputs:`` entry.

    Attributes
    ----------
    node, port : str
        Upstream node id (flattened, e.g. ``sub/lk``) and its output port.
    back_edge : bool
        Whether the packet comes from the previous timestamp (feedback).
    latest : bool
        Whether the input holds the upstream's latest packet (at this
        timestamp or earlier), for values that change rarely such as a mesh
        built on the first frame. It does not trigger the node.
    initial : Any
        The value a back edge or latest input delivers before the upstream
        has emitted anything (the first frame); ``None`` unless given.
    location : Location
        Where it was written.
    """

    node: str
    port: str
    back_edge: bool = False
    initial: Any = None
    location: Location = field(default_factory=lambda: Location(CLI))
    latest: bool = False

    def onto(self, target: Ref) -> Ref:
        """This reference (as written, at its location) pointed at ``target``'s port.

        Used where a reference names a subgraph's stream input or output: the
        modes of both apply and this one's ``initial`` wins.
        """
        return Ref(target.node, target.port, self.back_edge or target.back_edge,
                   self.initial if self.initial is not None else target.initial, self.location,
                   self.latest or target.latest)

    def text(self) -> str:
        mode = "@prev" if self.back_edge else "@latest" if self.latest else ""
        return f"{self.node}.{self.port}{mode}"


@dataclass
class NodeSpec:
    """One node of the flattened graph, before checking against its type."""

    id: str
    type: str
    location: Location
    params: dict[str, Any] = field(default_factory=dict)
    param_locations: dict[str, Location] = field(default_factory=dict)
    inputs: dict[str, Ref] = field(default_factory=dict)
    static: dict[str, Any] = field(default_factory=dict)
    static_locations: dict[str, Location] = field(default_factory=dict)
    flow: dict[str, Any] | None = None
    flow_location: Location | None = None
    type_location: Location | None = None
    scope: dict[str, Any] = field(default_factory=dict)
    unresolved: set[str] = field(default_factory=set)


@dataclass
class InputDecl:
    """A run-time value input of the graph (``-i name=value``)."""

    name: str
    default: Any = None
    required: bool = False
    description: str = ""


@dataclass
class GraphSpec:
    """A graph file flattened: nodes with unique ids, outputs, and the problems found."""

    file: str
    name: str
    description: str = ""
    inputs: dict[str, InputDecl] = field(default_factory=dict)
    input_values: dict[str, Any] = field(default_factory=dict)
    nodes: dict[str, NodeSpec] = field(default_factory=dict)
    outputs: dict[str, Ref] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    overrides: list[str] = field(default_factory=list)
    includes: dict[str, list[str]] = field(default_factory=dict)

    def unset_inputs(self) -> dict[str, str]:
        """Required inputs given no value (``require_inputs=False``): their placeholder → name."""
        return {f"<{name}>": name for name, decl in self.inputs.items()
                if decl.required and self.input_values.get(name) == f"<{name}>"}

    def as_dict(self) -> dict[str, Any]:
        """The graph after includes, substitution and overrides, as plain data."""
        nodes = {}
        for spec in self.nodes.values():
            entry: dict[str, Any] = {"type": spec.type}
            if spec.params:
                entry["params"] = spec.params
            if spec.inputs:
                entry["inputs"] = {name: ref.text() for name, ref in spec.inputs.items()}
            if spec.static:
                entry["static"] = spec.static
            if spec.flow:
                entry["flow"] = spec.flow
            nodes[spec.id] = entry
        return {
            "name": self.name,
            "description": self.description,
            "inputs": self.input_values,
            "nodes": nodes,
            "outputs": {name: ref.text() for name, ref in self.outputs.items()},
        }


class _Builder:
    """Flattens one graph file and its includes into a :class:`GraphSpec`."""

    def __init__(self, spec: GraphSpec, require_inputs: bool = True,
                 include_roots: list[Path] | None = None):
        self.spec = spec
        self.require_inputs = require_inputs
        self.include_roots = include_roots
        self.aliases: dict[tuple[str, str], Ref | None] = {}

    def problem(self, loc: Location, message: str, **kw: Any) -> None:
        self.spec.problems.append(Problem(loc, message, **kw))

    def load(
        self,
        path: Path,
        values: dict[str, Any],
        value_locations: dict[str, Location],
        prefix: str,
        stream_refs: dict[str, Ref],
        stack: tuple[Path, ...],
        base_scope: dict[str, Any],
    ) -> dict[str, Ref] | None:
        """Add the nodes of ``path`` under ``prefix``; return its outputs (None if unreadable)."""
        doc, problems = load_yaml_file(path)
        top = prefix == ""
        fname = str(path)
        if not top and (doc is None or not isinstance(doc, LineDict) or "nodes" not in doc):
            self.problem(Location(fname), "not a graph file (a YAML mapping with a 'nodes:' section); "
                         "its content is not shown")
            return None
        self.spec.problems.extend(problems)
        if doc is None:
            return None
        if not isinstance(doc, LineDict):
            self.problem(Location(fname, 1), "a graph file must be a mapping with a 'nodes:' section")
            return None
        for key in doc:
            if key not in TOP_KEYS:
                self.problem(
                    Location(fname, doc.line_of(key)),
                    f"unknown section '{key}'",
                    hint=suggest(key, TOP_KEYS) or "sections are " + ", ".join(TOP_KEYS),
                )
        if top:
            self.spec.name = str(doc.get("name") or path.stem)
            self.spec.description = str(doc.get("description") or "")

        scope = dict(base_scope)
        scope["graph_dir"] = str(path.parent.resolve())
        declared = self._input_decls(doc, fname)
        if top:
            self.spec.inputs = declared
        for name, given_at in value_locations.items():
            if name not in declared:
                self.problem(
                    given_at,
                    f"the graph has no input '{name}'",
                    hint=suggest(name, declared) or _listing("inputs", declared),
                )
        vars_ = doc.get("vars") or {}
        if not isinstance(vars_, dict):
            self.problem(Location(fname, doc.line_of("vars")), "'vars' must be a mapping")
            vars_ = {}
        scope.update(vars_)
        for name, decl in declared.items():
            if name in values:
                scope[name] = values[name]
            elif decl.required and top and not self.require_inputs:
                scope[name] = f"<{name}>"
            elif decl.required:
                where = Location(CLI) if top else Location(fname, doc.line_of("inputs"))
                how = f"give it with -i {name}=VALUE" if top else "pass it in the include's 'with:'"
                self.problem(where, f"required input '{name}' has no value", hint=how)
                scope[name] = None
            else:
                scope[name] = decl.default
        for name, value in list(vars_.items()):
            scope[name] = self._substitute(value, scope, Location(fname, vars_.line_of(name)))
        if top:
            self.spec.input_values = {n: scope[n] for n in declared}

        stream_names = self._stream_inputs(doc, fname)
        if not top:
            for name in stream_refs:
                if name not in stream_names:
                    loc = stream_refs[name].location
                    self.problem(loc, f"included graph {fname} has no stream input '{name}'",
                                 hint=suggest(name, stream_names) or _listing("stream inputs", stream_names))

        nodes = doc.get("nodes")
        if not isinstance(nodes, dict) or not nodes:
            self.problem(Location(fname, doc.line_of("nodes") or 1), "the graph has no 'nodes:' mapping")
            nodes = LineDict()
        for node_id, entry in nodes.items():
            loc = Location(fname, nodes.line_of(node_id))
            if not isinstance(node_id, str) or not _ID.match(node_id) or node_id == STREAM_INPUTS_NODE:
                self.problem(loc, f"invalid node id {node_id!r}",
                             hint="use letters, digits, '_' and '-'; 'inputs' is reserved")
                continue
            full_id = prefix + node_id
            if not isinstance(entry, dict):
                self.problem(loc, "a node entry must be a mapping with 'type:' (or 'include:')",
                             node=full_id)
                continue
            if "include" in entry:
                self._include(full_id, entry, loc, path, prefix, stream_refs, stack, base_scope, scope)
            else:
                self._node(full_id, entry, loc, prefix, stream_refs, scope)

        outputs: dict[str, Ref] = {}
        raw_outputs = doc.get("outputs") or {}
        if not isinstance(raw_outputs, dict):
            self.problem(Location(fname, doc.line_of("outputs")), "'outputs' must be a mapping")
            raw_outputs = {}
        for name, text in raw_outputs.items():
            ref = self._ref(text, Location(fname, raw_outputs.line_of(name)), prefix, stream_refs,
                            None, f"output '{name}'")
            if ref is not None:
                outputs[name] = ref
        return outputs

    def _input_decls(self, doc: LineDict, fname: str) -> dict[str, InputDecl]:
        raw = doc.get("inputs") or {}
        if not isinstance(raw, dict):
            self.problem(Location(fname, doc.line_of("inputs")), "'inputs' must be a mapping")
            return {}
        decls = {}
        for name, body in raw.items():
            loc = Location(fname, raw.line_of(name))
            if not isinstance(body, dict):
                body = {"default": body}
            for key in body:
                if key not in INPUT_DECL_KEYS:
                    self.problem(loc, f"input '{name}' has unknown key '{key}'",
                                 hint=suggest(key, INPUT_DECL_KEYS))
            required = bool(body.get("required", "default" not in body))
            decls[name] = InputDecl(name, body.get("default"), required, str(body.get("description", "")))
        return decls

    def _stream_inputs(self, doc: LineDict, fname: str) -> list[str]:
        raw = doc.get("stream_inputs") or []
        if isinstance(raw, dict):
            return list(raw)
        if isinstance(raw, list) and all(isinstance(x, str) for x in raw):
            return list(raw)
        self.problem(Location(fname, doc.line_of("stream_inputs")),
                     "'stream_inputs' must be a list of names")
        return []

    def _node(
        self,
        full_id: str,
        entry: LineDict,
        loc: Location,
        prefix: str,
        stream_refs: dict[str, Ref],
        scope: dict[str, Any],
    ) -> None:
        fname = loc.file
        for key in entry:
            if key not in NODE_KEYS:
                self.problem(Location(fname, entry.line_of(key)), f"unknown key '{key}'",
                             node=full_id, hint=suggest(key, NODE_KEYS))
        node_type = entry.get("type")
        if not isinstance(node_type, str):
            self.problem(loc, "missing 'type:' (the node type, see `nodeflow nodes`)", node=full_id)
            node_type = ""
        spec = NodeSpec(full_id, node_type, loc, scope=scope,
                        type_location=Location(fname, entry.line_of("type")))
        params = entry.get("params") or {}
        if not isinstance(params, dict):
            self.problem(Location(fname, entry.line_of("params")), "'params' must be a mapping",
                         node=full_id)
            params = {}
        for name, value in params.items():
            spec.params[name] = copy.deepcopy(value)
            spec.param_locations[name] = Location(fname, getattr(params, "line_of", lambda _: None)(name))
        inputs = entry.get("inputs") or {}
        if not isinstance(inputs, dict):
            self.problem(Location(fname, entry.line_of("inputs")), "'inputs' must be a mapping",
                         node=full_id)
            inputs = {}
        for port, text in inputs.items():
            ref = self._ref(text, Location(fname, inputs.line_of(port)), prefix, stream_refs,
                            full_id, f"input '{port}'")
            if ref is not None:
                spec.inputs[port] = ref
        static = entry.get("static") or {}
        if not isinstance(static, dict):
            self.problem(Location(fname, entry.line_of("static")), "'static' must be a mapping",
                         node=full_id)
            static = {}
        for name, value in static.items():
            spec.static[name] = value
            spec.static_locations[name] = Location(fname, static.line_of(name))
        if "flow" in entry:
            spec.flow = dict(entry["flow"]) if isinstance(entry["flow"], dict) else entry["flow"]
            spec.flow_location = Location(fname, entry.line_of("flow"))
        if full_id in self.spec.nodes or (full_id, "") in self.aliases:
            self.problem(loc, f"duplicate node id '{full_id}'")
            return
        self.spec.nodes[full_id] = spec

    def _include(
        self,
        full_id: str,
        entry: LineDict,
        loc: Location,
        path: Path,
        prefix: str,
        stream_refs: dict[str, Ref],
        stack: tuple[Path, ...],
        base_scope: dict[str, Any],
        scope: dict[str, Any],
    ) -> None:
        fname = loc.file
        for key in entry:
            if key not in INCLUDE_KEYS:
                self.problem(Location(fname, entry.line_of(key)), f"unknown key '{key}' in an include",
                             node=full_id, hint=suggest(key, INCLUDE_KEYS))
        target = (path.parent / str(self._substitute(entry["include"], scope,
                                                    Location(fname, entry.line_of("include"))))).resolve()
        if target in stack:
            chain = " -> ".join(p.name for p in (*stack, target))
            self.problem(loc, f"include cycle: {chain}", node=full_id)
            return
        if self.include_roots is not None and not any(target.is_relative_to(root)
                                                      for root in self.include_roots):
            self.problem(Location(fname, entry.line_of("include")),
                         f"include {target} is outside the graph's folder and the shipped graphs",
                         node=full_id, hint="--allow-any-include allows it")
            return
        if not target.is_file():
            self.problem(Location(fname, entry.line_of("include")),
                         f"included graph file not found: {target}", node=full_id)
            return
        with_ = entry.get("with") or {}
        values = {k: self._substitute(v, scope, Location(fname, with_.line_of(k)))
                  for k, v in with_.items()} if isinstance(with_, dict) else {}
        value_locations = {k: Location(fname, with_.line_of(k)) for k in values}
        inner_refs: dict[str, Ref] = {}
        inputs = entry.get("inputs") or {}
        for name, text in (inputs.items() if isinstance(inputs, dict) else []):
            ref = self._ref(text, Location(fname, inputs.line_of(name)), prefix, stream_refs,
                            full_id, f"stream input '{name}'")
            if ref is not None:
                inner_refs[name] = ref
        self.aliases[(full_id, "")] = None
        outputs = self.load(target, values, value_locations, full_id + "/", inner_refs,
                            (*stack, target), base_scope)
        for name, ref in (outputs or {}).items():
            self.aliases[(full_id, name)] = ref

    def _ref(
        self,
        value: Any,
        loc: Location,
        prefix: str,
        stream_refs: dict[str, Ref],
        node: str | None,
        what: str,
    ) -> Ref | None:
        back_edge, latest, initial = False, False, None
        if isinstance(value, dict):
            for key in value:
                if key not in REF_KEYS:
                    self.problem(loc, f"unknown key '{key}'", node=node, field=what,
                                 hint=suggest(key, REF_KEYS))
            back_edge = bool(value.get("back_edge", False))
            latest = bool(value.get("latest", False))
            initial = value.get("initial")
            value = value.get("from")
        if not isinstance(value, str) or not _REF.match(value):
            self.problem(loc, f"{value!r} is not a reference", node=node, field=what,
                         hint="write 'node.port', 'node.port@prev' (previous timestamp) "
                         "or 'node.port@latest' (latest packet)")
            return None
        m = _REF.match(value)
        back_edge = back_edge or m["mode"] == "@prev"
        latest = latest or m["mode"] == "@latest"
        if back_edge and latest:
            self.problem(loc, "an input is either a back edge (@prev) or latest (@latest), not both",
                         node=node, field=what)
        if m["node"] == STREAM_INPUTS_NODE:
            outer = stream_refs.get(m["port"])
            if outer is None:
                if prefix == "":
                    self.problem(loc, f"'{value}' refers to a stream input, which only an included "
                                 "graph receives", node=node, field=what)
                else:
                    self.problem(loc, f"stream input '{m['port']}' is not connected by the include",
                                 node=node, field=what)
                return None
            return Ref("", "", back_edge, initial, loc, latest).onto(outer)
        return Ref(prefix + m["node"], m["port"], back_edge, initial, loc, latest)

    def resolve_aliases(self) -> None:
        """Point references to an include's outputs at the node inside it."""
        def resolve(ref: Ref) -> Ref:
            target = self.aliases.get((ref.node, ref.port))
            if target is None:
                return ref
            return ref.onto(resolve(target))
        for spec in self.spec.nodes.values():
            spec.inputs = {port: resolve(ref) for port, ref in spec.inputs.items()}
        self.spec.outputs = {name: resolve(ref) for name, ref in self.spec.outputs.items()}
        for node, port in self.aliases:
            if port:
                self.spec.includes.setdefault(node, []).append(port)
            else:
                self.spec.includes.setdefault(node, [])

    def _substitute(self, value: Any, scope: dict[str, Any], loc: Location,
                    node: str | None = None) -> Any:
        """Replace ``${name}`` (and ``${env:NAME}``); a whole-string reference keeps its type."""
        if isinstance(value, str):
            whole = _VAR.fullmatch(value)
            if whole:
                return self._lookup(whole.group(1), scope, loc, node)
            return _VAR.sub(lambda m: str(self._lookup(m.group(1), scope, loc, node)), value)
        if isinstance(value, dict):
            return {k: self._substitute(v, scope, loc, node) for k, v in value.items()}
        if isinstance(value, list):
            return [self._substitute(v, scope, loc, node) for v in value]
        return value

    def _lookup(self, name: str, scope: dict[str, Any], loc: Location, node: str | None) -> Any:
        name = name.strip()
        if name.startswith("env:"):
            env = name[4:]
            if env in os.environ:
                return os.environ[env]
            self.problem(loc, f"environment variable '{env}' is not set", node=node)
            return ""
        if name in scope:
            return scope[name]
        self.problem(loc, f"unknown variable '${{{name}}}'", node=node,
                     hint=suggest(name, scope) or _listing("variables", scope))
        return ""

    def apply_overrides(self, overrides: list[str]) -> None:
        """Apply ``node.param=value`` / ``node.type=Type`` / ``node.flow.key=value``."""
        for text in overrides:
            loc = Location(f"{CLI} -s {text}")
            key, sep, raw = text.partition("=")
            parts = key.strip().split(".")
            node_id, path_parts = parts[0], parts[1:]
            if not sep or not path_parts or not all(path_parts):
                self.problem(loc, "an override is written node.param=value or node.type=Type")
                continue
            spec = self.spec.nodes.get(node_id)
            if spec is None:
                known = list(self.spec.nodes)
                self.problem(loc, f"no node '{node_id}' to override",
                             hint=suggest(node_id, known) or _listing("nodes", known))
                continue
            value = parse_scalar(raw)
            head = path_parts[0]
            if head == "type" and len(path_parts) == 1:
                spec.type = str(value)
                spec.type_location = loc
            elif head == "flow":
                if len(path_parts) != 2:
                    self.problem(loc, "write node.flow.max_in_flight=N or node.flow.policy=NAME")
                    continue
                spec.flow = dict(spec.flow or {})
                spec.flow[path_parts[1]] = value
                spec.flow_location = loc
            else:
                if head == "params":
                    path_parts = path_parts[1:]
                    if not path_parts:
                        self.problem(loc, "name the parameter: node.param=value")
                        continue
                target = spec.params
                for part in path_parts[:-1]:
                    if not isinstance(target.get(part), dict):
                        target[part] = {}
                    target = target[part]
                target[path_parts[-1]] = value
                spec.param_locations[path_parts[0]] = loc
            self.spec.overrides.append(text)

    def substitute_nodes(self) -> None:
        for spec in self.spec.nodes.values():
            for k, v in spec.params.items():
                before = len(self.spec.problems)
                spec.params[k] = self._substitute(
                    v, spec.scope, spec.param_locations.get(k, spec.location), spec.id)
                if len(self.spec.problems) > before:
                    spec.unresolved.add(k)
            spec.static = {
                k: self._substitute(v, spec.scope, spec.static_locations[k], spec.id)
                for k, v in spec.static.items()
            }
            if isinstance(spec.flow, dict):
                spec.flow = self._substitute(spec.flow, spec.scope, spec.flow_location, spec.id)


def _listing(what: str, names: Any) -> str:
    names = sorted(names)
    if not names:
        return f"there are no {what}"
    shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
    return f"{what}: {shown}"


def load_spec(
    path: str | Path,
    inputs: dict[str, Any] | None = None,
    overrides: list[str] | None = None,
    out_dir: str | Path | None = None,
    require_inputs: bool = True,
    allow_any_include: bool = False,
) -> GraphSpec:
    """Read a graph file into a flat :class:`GraphSpec`, collecting problems.

    Parameters
    ----------
    path : str or Path
        The graph file.
    inputs : dict, optional
        Values of the graph's declared inputs (``-i name=value``); strings
        are parsed as YAML scalars.
    overrides : list of str, optional
        ``node.param=value``, ``node.type=Type`` or ``node.flow.key=value``.
    out_dir : str or Path, optional
        The run's output folder, available to the graph as ``${out}``.
    require_inputs : bool
        False fills required inputs that have no value with ``<name>``
        placeholders (to draw or list a graph without running it).
    allow_any_include : bool
        Let ``include:`` name any file; by default an include must lie in the
        graph file's folder (or below it) or among the shipped graphs.
    """
    path = Path(path)
    spec = GraphSpec(file=str(path), name=path.stem)
    roots = None if allow_any_include else [path.resolve().parent, SHIPPED_GRAPHS]
    builder = _Builder(spec, require_inputs, roots)
    values = {k: parse_scalar(v) if isinstance(v, str) else v for k, v in (inputs or {}).items()}
    base_scope: dict[str, Any] = {"out": str(out_dir) if out_dir is not None else ""}
    outputs = builder.load(path, values, {k: Location(f"{CLI} -i {k}=") for k in values}, "", {},
                           (path.resolve(),), base_scope)
    spec.outputs = outputs or {}
    builder.resolve_aliases()
    builder.apply_overrides(list(overrides or []))
    builder.substitute_nodes()
    return spec
