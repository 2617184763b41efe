"""Drawing a graph as Graphviz DOT, and rendering it when Graphviz is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from ._graph import Graph


def to_dot(graph: Graph) -> str:
    """The graph in DOT: one box per node (type, non-default properties, lookahead), one
    edge per link labelled with its caps."""
    lines = ["digraph pipeline {", '  rankdir=LR;', '  node [shape=box, style="rounded,filled", fillcolor="#eef3fb", fontname="Helvetica"];', '  edge [fontname="Helvetica", fontsize=9];']
    for name, node in graph.nodes.items():
        details = []
        for key, value in vars(node.props).items():
            text = str(value)
            details.append(f"{key}={text if len(text) < 28 else '…' + text[-26:]}")
        if node.lookahead():
            details.append(f"lookahead {node.lookahead()} frames")
        label = "\\n".join([f"{name} ({node.type_name})"] + details).replace('"', '\\"')
        color = "#e4f4e4" if node.is_source() else ("#fbeee4" if not node.outputs else "#eef3fb")
        lines.append(f'  "{name}" [label="{label}", fillcolor="{color}"];')
    for link in graph.links:
        caps = graph.nodes[link.src].out_caps
        label = caps.describe() if caps else ""
        if link.dst_pad != "sink":
            label = f"{label}\\n→ {link.dst_pad}"
        lines.append(f'  "{link.src}" -> "{link.dst}" [label="{label}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_graph(graph: Graph, output: str | Path) -> Path:
    """Write DOT to ``output``; a ``.svg`` or ``.png`` name is rendered with Graphviz's
    ``dot``, which must then be installed. Returns the path written."""
    path = Path(output)
    dot = to_dot(graph)
    if path.suffix.lower() in (".svg", ".png", ".pdf"):
        exe = shutil.which("dot")
        if exe is None:
            raise FileNotFoundError("rendering needs Graphviz's 'dot' (apt-get install graphviz); write a .dot file instead")
        subprocess.run([exe, f"-T{path.suffix[1:].lower()}", "-o", str(path)], input=dot.encode(), check=True)
    else:
        path.write_text(dot, encoding="utf-8")
    return path
