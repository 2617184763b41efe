"""Drawing a graph as Graphviz DOT, and rendering it when Graphviz is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from ._graph import Graph


def to_dot(graph: Graph) -> str:
    """The graph in DOT: one box per node (name, type, the properties set away from their
    defaults, lookahead), one edge per link labelled with the stream's size and rate, the
    metadata keys the upstream node adds, request pads and caps filters; each group a
    framed cluster."""
    lines = ["digraph pipeline {", '  rankdir=TB;', '  node [shape=box, style="rounded,filled", fillcolor="#eef3fb", fontname="Helvetica", fontsize=11];', '  edge [fontname="Helvetica", fontsize=9];']
    inner = {m for members in graph.groups.values() for m in members}
    for name in graph.groups:
        if name not in inner:
            lines += _cluster(graph, name, "  ")
    for name, node in graph.nodes.items():
        details = []
        for key, value in vars(node.props).items():
            if value == _default(node.Props, key) or value in ("", None):
                continue
            text = str(value).lower() if isinstance(value, bool) else str(value)  # as YAML writes it
            details.append(f"{key}={text if len(text) < 24 else '…' + text[-22:]}")
        if node.lookahead():
            details.append(f"lookahead {node.lookahead()} frames")
        label = "\\n".join([f"{name} ({node.type_name})"] + details).replace('"', '\\"')
        color = "#e4f4e4" if node.is_source() else ("#fbeee4" if not node.outputs else "#eef3fb")
        style = ""
        if name in graph.idle:  # drawn as written, marked as not running
            label += "\\n(gets no frames: does not run)"
            color, style = "#f2f2f2", ', style="rounded,filled,dashed"'
        lines.append(f'  "{name}" [label="{label}", fillcolor="{color}"{style}];')
    for link in graph.links:
        src = graph.nodes[link.src]
        caps = src.out_caps
        label = ""
        if caps is not None:
            size = f"{caps.width}x{caps.height}" if caps.width else ""
            rate = f" @{float(caps.rate):g}" if caps.rate else ""
            label = size + rate
            if src.provides:
                label += "\\n+ " + ", ".join(sorted(src.provides))
        if link.src_pad != "src":
            label += f"\\n{link.src_pad} →"
        if link.dst_pad != "sink":
            label += f"\\n→ {link.dst_pad}"
        for caps_filter in link.caps:
            label += "\\nfilter " + caps_filter.text.replace('"', '\\"')
        lines.append(f'  "{link.src}" -> "{link.dst}" [label="{label}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def _cluster(graph: Graph, name: str, indent: str) -> list[str]:
    """A group as a DOT cluster holding its nodes and inner groups."""
    out = [f'{indent}subgraph "cluster_{name}" {{', f'{indent}  label="{name}"; style="dashed"; fontname="Helvetica"; fontsize=10;']
    for member in graph.groups[name]:
        out += _cluster(graph, member, indent + "  ") if member in graph.groups else [f'{indent}  "{member}";']
    return out + [f"{indent}}}"]


def _default(props_cls: type, name: str) -> object:
    import dataclasses

    field = next(f for f in dataclasses.fields(props_cls) if f.name == name)
    return None if field.default is dataclasses.MISSING else field.default


def write_graph(graph: Graph, output: str | Path) -> Path:
    """Write DOT to ``output``; a ``.svg`` or ``.png`` name is rendered with Graphviz's
    ``dot``, which must then be installed. Returns the path written."""
    return write_dot(to_dot(graph), output)


def write_dot(dot: str, output: str | Path) -> Path:
    """Write the DOT text ``dot`` to ``output``, rendered as for :func:`write_graph`."""
    path = Path(output)
    if path.suffix.lower() in (".svg", ".png", ".pdf"):
        exe = shutil.which("dot")
        if exe is None:
            raise FileNotFoundError("rendering needs Graphviz's 'dot' (apt-get install graphviz); write a .dot file instead")
        subprocess.run([exe, f"-T{path.suffix[1:].lower()}", "-o", str(path)], input=dot.encode(), check=True)
    else:
        path.write_text(dot, encoding="utf-8")
    return path
