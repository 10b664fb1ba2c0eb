"""Drawing a graph as Graphviz DOT or Mermaid (``nodeflow graph``)."""

from __future__ import annotations

import re

from nodeflow.validate import CompiledGraph


def _mermaid_id(node_id: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", node_id)


def to_dot(graph: CompiledGraph) -> str:
    """DOT text: boxes ``id / Type``, edges labelled ``out → in``, back edges dashed."""
    lines = [f'digraph "{graph.spec.name}" {{', "  rankdir=LR;",
             '  node [shape=box, style="rounded,filled", fillcolor="#f4f4f4", fontname="Helvetica"];',
             '  edge [fontname="Helvetica", fontsize=10];']
    for nid, cn in graph.nodes.items():
        shape = ', shape=invhouse, fillcolor="#dbeafe"' if cn.cls.is_source else ""
        lines.append(f'  "{nid}" [label="{nid}\\n{cn.cls.type_name}"{shape}];')
    for e in graph.edges:
        label = f"{e.src_port} → {e.dst_port}"
        style = ', style=dashed, constraint=false, label="' + label + ' (prev)"' if e.back_edge \
            else f', label="{label}"'
        lines.append(f'  "{e.src}" -> "{e.dst}" [{style.lstrip(", ")}];')
    for name, (nid, port) in graph.outputs.items():
        lines.append(f'  "out:{name}" [label="{name}", shape=note, fillcolor="#dcfce7"];')
        lines.append(f'  "{nid}" -> "out:{name}" [label="{port}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def to_mermaid(graph: CompiledGraph) -> str:
    """Mermaid flowchart text; back edges are dotted arrows."""
    lines = ["flowchart LR"]
    for nid, cn in graph.nodes.items():
        mid = _mermaid_id(nid)
        left, right = ("[/", "/]") if cn.cls.is_source else ("[", "]")
        lines.append(f'  {mid}{left}"{nid}<br/><i>{cn.cls.type_name}</i>"{right}')
    for e in graph.edges:
        a, b = _mermaid_id(e.src), _mermaid_id(e.dst)
        label = f"{e.src_port} → {e.dst_port}"
        if e.back_edge:
            lines.append(f'  {a} -. "{label} (prev)" .-> {b}')
        else:
            lines.append(f'  {a} -- "{label}" --> {b}')
    for name, (nid, port) in graph.outputs.items():
        oid = "out_" + _mermaid_id(name)
        lines.append(f'  {oid}(["{name}"])')
        lines.append(f'  {_mermaid_id(nid)} -- "{port}" --> {oid}')
    return "\n".join(lines) + "\n"
