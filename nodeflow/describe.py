"""What ``nodeflow nodes`` prints: every registered type's ports and params."""

from __future__ import annotations

from typing import Any

from nodeflow.node import Node
from nodeflow.registry import Registry

_BOUNDS = (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
           ("exclusiveMaximum", "<"))


def _param_type(prop: dict[str, Any]) -> str:
    if "enum" in prop:
        return " | ".join(repr(v) for v in prop["enum"])
    if "const" in prop:
        return repr(prop["const"])
    if "anyOf" in prop:
        return " | ".join(_param_type(p) for p in prop["anyOf"])
    if prop.get("type") == "array":
        return f"list[{_param_type(prop.get('items', {}))}]"
    return str(prop.get("type", "any"))


def describe_type(cls: type[Node]) -> dict[str, Any]:
    """The contract of a node type as plain data."""
    schema = cls.Params.model_json_schema()
    required = set(schema.get("required", []))
    params = {}
    for name, prop in schema.get("properties", {}).items():
        bounds = [f"{sym} {prop[key]}" for key, sym in _BOUNDS if key in prop]
        params[name] = {
            "type": _param_type(prop),
            "default": None if name in required else cls.Params.model_fields[name].get_default(
                call_default_factory=True),
            "required": name in required,
            "range": ", ".join(bounds),
            "description": prop.get("description", ""),
        }
    return {
        "type": cls.type_name,
        "module": cls.__module__,
        "summary": cls.doc_summary(),
        "source": cls.is_source,
        "inputs": {n: {"type": p.type.describe(), "optional": p.optional,
                       "description": p.description} for n, p in cls.input_ports.items()},
        "outputs": {n: {"type": p.type.describe(), "description": p.description}
                    for n, p in cls.output_ports.items()},
        "static": {n: {"optional": s.optional, "description": s.description}
                   for n, s in cls.static_inputs.items()},
        "params": params,
        "vectorised_batch": cls.overrides_batch(),
        "cacheable": cls.cacheable,
    }


def describe_text(info: dict[str, Any]) -> str:
    """One node type as readable text."""
    kind = "source" if info["source"] else "node"
    lines = [f"{info['type']}  ({kind}, {info['module']})", f"  {info['summary']}"]
    for title, key in (("inputs", "inputs"), ("outputs", "outputs")):
        if info[key]:
            lines.append(f"  {title}:")
            for name, port in info[key].items():
                opt = ", optional" if port.get("optional") else ""
                desc = f" — {port['description']}" if port["description"] else ""
                lines.append(f"    {name}: {port['type']}{opt}{desc}")
    if info["static"]:
        lines.append("  static:")
        for name, s in info["static"].items():
            opt = " (optional)" if s["optional"] else ""
            lines.append(f"    {name}{opt} — {s['description']}")
    if info["params"]:
        lines.append("  params:")
        for name, p in info["params"].items():
            default = "required" if p["required"] else f"= {p['default']!r}"
            rng = f" [{p['range']}]" if p["range"] else ""
            desc = f" — {p['description']}" if p["description"] else ""
            lines.append(f"    {name}: {p['type']} {default}{rng}{desc}")
    return "\n".join(lines)


def describe_markdown(infos: list[dict[str, Any]]) -> str:
    """The node reference as a Markdown page (``docs/nodes.md``, ``nodeflow nodes --format markdown``)."""
    out = ["# Node reference", "",
           "Generated from the registry by `nodeflow nodes --format markdown -o docs/nodes.md`; "
           "a test keeps it equal to what the code declares.", ""]
    out += [f"* [{i['type']}](#{i['type'].lower()}) — {i['summary']}" for i in infos]
    for info in infos:
        kind = "source" if info["source"] else "node"
        out += ["", f"## {info['type']}", "", f"{info['summary']} *({kind}, `{info['module']}`)*"]
        rows = []
        for key in ("inputs", "outputs"):
            for name, port in info[key].items():
                opt = " (optional)" if port.get("optional") else ""
                what = _cell(port["description"])
                rows.append(f"| {key[:-1]} | `{name}` | `{port['type']}`{opt} | {what} |")
        for name, st in info["static"].items():
            opt = " (optional)" if st["optional"] else ""
            rows.append(f"| static | `{name}` | file{opt} | {_cell(st['description'])} |")
        for name, par in info["params"].items():
            default = "required" if par["required"] else f"`{par['default']!r}`"
            rng = f" [{par['range']}]" if par["range"] else ""
            rows.append(f"| param | `{name}` | `{_cell(par['type'])}` = {_cell(default)}{rng} | "
                        f"{_cell(par['description'])} |")
        if rows:
            out += ["", "| | name | type | what |", "|---|---|---|---|", *rows]
    return "\n".join(out) + "\n"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def describe_all(registry: Registry) -> list[dict[str, Any]]:
    return [describe_type(registry.get(name)) for name in registry.names()]
