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


def to_png(graph: CompiledGraph, path: str, dpi: int = 130) -> None:
    """Render the graph left to right with matplotlib (sources blue, back edges dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx

    layers = list(nx.topological_generations(graph.dag))
    pos = {}
    for x, layer in enumerate(layers):
        for y, nid in enumerate(sorted(layer, key=list(graph.nodes).index)):
            pos[nid] = (x * 2.6, -(y - (len(layer) - 1) / 2) * 1.3)
    width = max(6.0, 2.4 * len(layers))
    height = max(2.5, 1.2 * max(len(layer) for layer in layers) + 1)
    fig, ax = plt.subplots(figsize=(width, height))
    for e in graph.edges:
        (x0, y0), (x1, y1) = pos[e.src], pos[e.dst]
        if e.back_edge:
            style = dict(arrowstyle="-|>", linestyle="--", color="#b45309",
                         connectionstyle="arc3,rad=-0.9" if e.src == e.dst else "arc3,rad=-0.35")
            if e.src == e.dst:
                x1, y1 = x1 + 0.4, y1
                x0, y0 = x0 - 0.4, y0
            ax.annotate("", (x1, y1 + 0.25), (x0, y0 + 0.25), arrowprops=style)
            ax.text((x0 + x1) / 2, max(y0, y1) + 0.75, f"{e.src_port} → {e.dst_port} (prev)",
                    ha="center", fontsize=7, color="#b45309")
        else:
            ax.annotate("", (x1 - 0.9, y1), (x0 + 0.9, y0),
                        arrowprops=dict(arrowstyle="-|>", color="#475569"))
            ax.text((x0 + x1) / 2, (y0 + y1) / 2 + 0.08, f"{e.src_port} → {e.dst_port}",
                    ha="center", fontsize=7, color="#334155")
    for nid, (x, y) in pos.items():
        cn = graph.nodes[nid]
        face = "#dbeafe" if cn.cls.is_source else "#f1f5f9"
        ax.text(x, y, f"{nid}\n{cn.cls.type_name}", ha="center", va="center", fontsize=9,
                bbox=dict(boxstyle="round,pad=0.5", facecolor=face, edgecolor="#64748b"))
    xs = [p[0] for p in pos.values()]
    ys = [p[1] for p in pos.values()]
    ax.set_xlim(min(xs) - 1.3, max(xs) + 1.3)
    ax.set_ylim(min(ys) - 1.0, max(ys) + 1.4)
    ax.set_axis_off()
    ax.set_title(graph.spec.name, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
