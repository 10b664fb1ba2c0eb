"""A JSON Schema of graph files, generated from the registered node types.

Point an editor at it (``# yaml-language-server: $schema=graph.schema.json``)
to get completion of node types, parameter names and ports, and checking of
parameter types and ranges while typing. Any parameter may also be a
``${var}`` string.
"""

from __future__ import annotations

from typing import Any

from nodeflow.registry import Registry
from nodeflow.validate import FlowSpec

REF_PATTERN = r"^[A-Za-z_][A-Za-z0-9_/-]*\.[A-Za-z_][A-Za-z0-9_]*(@prev|@latest)?$"
VAR_STRING = {"type": "string", "pattern": r"\$\{[^}]+\}"}


def _ref_schema(description: str) -> dict[str, Any]:
    return {
        "description": description,
        "anyOf": [
            {"type": "string", "pattern": REF_PATTERN},
            {"type": "object", "additionalProperties": False, "required": ["from"],
             "properties": {"from": {"type": "string", "pattern": REF_PATTERN},
                            "back_edge": {"type": "boolean"}, "latest": {"type": "boolean"},
                            "initial": {}}},
        ],
    }


def _hoist(schema: dict[str, Any], prefix: str, defs: dict[str, Any]) -> dict[str, Any]:
    """Move a pydantic schema's ``$defs`` into the shared ones, renaming its refs."""
    local = schema.pop("$defs", {})

    def rename(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: (f"#/$defs/{prefix}.{v.split('/')[-1]}" if k == "$ref" else rename(v))
                    for k, v in obj.items()}
        if isinstance(obj, list):
            return [rename(v) for v in obj]
        return obj

    for name, body in local.items():
        defs[f"{prefix}.{name}"] = rename(body)
    return rename(schema)


def graph_schema(registry: Registry) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of graph files for the types in ``registry``."""
    defs: dict[str, Any] = {}
    branches = []
    names = registry.names()
    for name in names:
        cls = registry.get(name)
        params = _hoist(cls.Params.model_json_schema(), name, defs)
        for key, prop in params.get("properties", {}).items():
            params["properties"][key] = {"anyOf": [prop, VAR_STRING],
                                         "description": prop.get("description", "")}
        params.pop("title", None)
        inputs = {port: _ref_schema(f"{p.type.describe()}{' (optional)' if p.optional else ''}"
                                    f" {p.description}".strip())
                  for port, p in cls.input_ports.items()}
        body: dict[str, Any] = {
            "type": "object",
            "description": cls.doc_summary(),
            "properties": {
                "type": {"const": name},
                "description": {"type": "string"},
                "params": params,
                "inputs": {"type": "object", "properties": inputs, "additionalProperties": False,
                           "required": [p for p, d in cls.input_ports.items() if not d.optional]},
                "static": {"type": "object", "additionalProperties": False,
                           "properties": {s: {"type": "string", "description": d.description}
                                          for s, d in cls.static_inputs.items()}},
            },
            "additionalProperties": False,
        }
        if cls.is_source:
            body["properties"]["flow"] = FlowSpec.model_json_schema()
        defs[f"node.{name}"] = body
        branches.append({"if": {"properties": {"type": {"const": name}}, "required": ["type"]},
                         "then": {"$ref": f"#/$defs/node.{name}"}})
    node = {
        "type": "object",
        "properties": {"type": {"enum": names, "description": "node type (nodeflow nodes)"}},
        "allOf": branches,
    }
    include = {
        "type": "object", "required": ["include"], "additionalProperties": False,
        "properties": {"include": {"type": "string"}, "with": {"type": "object"},
                       "inputs": {"type": "object", "additionalProperties": _ref_schema("")},
                       "description": {"type": "string"}},
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "nodeflow graph",
        "type": "object",
        "additionalProperties": False,
        "required": ["nodes"],
        "properties": {
            "name": {"type": "string"},
            "description": {"type": "string"},
            "inputs": {"type": "object", "additionalProperties": {
                "anyOf": [{"type": "object", "additionalProperties": False, "properties": {
                    "default": {}, "description": {"type": "string"},
                    "required": {"type": "boolean"}}}, {"type": ["string", "number", "boolean"]}]}},
            "vars": {"type": "object"},
            "stream_inputs": {"anyOf": [{"type": "array", "items": {"type": "string"}},
                                        {"type": "object", "additionalProperties": {"type": "string"}}]},
            "nodes": {"type": "object", "additionalProperties": {
                "anyOf": [{"$ref": "#/$defs/include"}, {"$ref": "#/$defs/node"}]}},
            "outputs": {"type": "object",
                        "additionalProperties": {"type": "string", "pattern": REF_PATTERN}},
        },
        "$defs": {"node": node, "include": include, **defs},
    }
