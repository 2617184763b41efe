"""Turning a :class:`PipelineSpec` into a validated graph of node instances.

Everything is checked before any frame moves, and every problem is reported at once:
node types, properties, pads, links, cycles, then caps in topological order.
"""

from __future__ import annotations

import dataclasses
import os
from collections import deque
from dataclasses import dataclass, field
from fractions import Fraction

from ._caps import Caps
from ._errors import PipelineError, Problem, shown_value
from ._linking import Link, Linker, template_of
from ._node import Node
from ._props import build_props, prop_infos
from ._registry import Registry, missing_module
from ._spec import NodeSpec, PipelineSpec


@dataclass
class Graph:
    """A validated pipeline: node instances in topological order, and their links."""

    nodes: dict[str, Node]
    links: list[Link]
    file: str | None = None
    description: str = ""
    max_latency_ms: float | None = None
    """The latency budget the graph was checked against: given when it was built, else the
    file's ``max_latency``, else :data:`DEFAULT_MAX_LATENCY_MS` when it is live; None for
    a file pipeline without one."""
    groups: dict[str, list[str]] = field(default_factory=dict)
    """Each group's members (node or group names) as written, for drawing."""
    record: str | None = None
    """The pipeline file's own ``record`` folder, if it sets one (a live run is recorded there)."""
    spec: PipelineSpec | None = field(default=None, repr=False, compare=False)
    """The description the graph was built from (a recording keeps it)."""
    idle: dict[str, str] = field(default_factory=dict)
    """Nodes that can get no frames, each with why: an input pad linked nowhere, or a node
    before it that is idle. They are drawn but not configured, and a run leaves them out
    with a warning, as gst-launch accepts such lines and their elements never see data."""

    def files(self) -> list[tuple[str, str, str, str]]:
        """(``"read"`` or ``"write"``, path, node, property) of every file the nodes name."""
        return file_uses(self.nodes)

    def inputs_of(self, name: str) -> list[Link]:
        """Links into ``name``."""
        return [link for link in self.links if link.dst == name]

    def outputs_of(self, name: str) -> list[Link]:
        """Links out of ``name``."""
        return [link for link in self.links if link.src == name]

    @property
    def live(self) -> bool:
        """True when any source is live (a camera, or a file paced at its native rate)."""
        return is_live(self.nodes)

    def idle_chains(self) -> list[tuple[str, str, list[str]]]:
        """Each idle node that no idle node feeds, with why it is idle and the idle nodes
        after it (topological order): one entry per place a line leaves a pad unlinked."""
        chains = []
        for name, why in self.idle.items():
            if any(link.src in self.idle for link in self.inputs_of(name)):
                continue
            after, seen = [], {name}
            for other in self.idle:
                if other not in seen and any(link.src in seen for link in self.inputs_of(other)):
                    seen.add(other)
                    after.append(other)
            chains.append((name, why, after))
        return chains

    def lookahead_ms(self) -> tuple[float, list[tuple[str, float]]]:
        """The largest declared lookahead along any source-to-sink path, in milliseconds,
        and the nodes on that path that contribute (name, ms)."""
        return lookahead_ms(self.nodes, self.links)


DEFAULT_MAX_LATENCY_MS = 500.0
"""The latency budget of a live pipeline that sets none."""


def is_live(nodes: dict[str, Node]) -> bool:
    """True when any of ``nodes`` is a configured live source."""
    return any(node.out_caps is not None and node.out_caps.extra.get("live", False)
               for node in nodes.values() if node.is_source())


def lookahead_ms(nodes: dict[str, Node], links: list[Link]) -> tuple[float, list[tuple[str, float]]]:
    """See :meth:`Graph.lookahead_ms`; ``nodes`` in topological order."""
    best: dict[str, tuple[float, list[tuple[str, float]]]] = {}
    for name, node in nodes.items():
        ups = [best[link.src] for link in links if link.dst == name]
        base = max(ups, key=lambda item: item[0]) if ups else (0.0, [])
        frames = node.lookahead()
        rate = next((c.rate for c in node.in_caps.values() if c.rate), None) or Fraction(30)
        ms = frames * 1000.0 / float(rate)
        best[name] = (base[0] + ms, base[1] + ([(name, ms)] if frames else []))
    sinks = [best[n] for n, node in nodes.items() if not node.outputs]
    return max(sinks, key=lambda item: item[0]) if sinks else (0.0, [])


def latency_problem(nodes: dict[str, Node], links: list[Link], max_latency_ms: float | None, file: str | None = None,
                    line: int | None = None) -> Problem | None:
    """Why the declared lookahead of configured ``nodes`` (topological order) does not fit
    ``max_latency_ms``, or None when it fits or there is no budget. The one check of the
    budget, made when a graph is built and when :class:`Pipeline` is given another budget."""
    if max_latency_ms is None:
        return None
    declared, parts = lookahead_ms(nodes, links)
    if declared <= max_latency_ms:
        return None
    names = ", ".join(f"{name} {ms:.0f} ms" for name, ms in parts)
    return Problem(f"the declared lookahead of {declared:.0f} ms ({names}) does not fit the latency budget of "
                   f"{max_latency_ms:.0f} ms; raise --max-latency or shrink the windows", file, line)


def build_graph(spec: PipelineSpec, registry: Registry, *, max_latency_ms: float | None = None) -> Graph:
    """Validate ``spec`` against ``registry`` and configure every node; PipelineError lists
    every problem found.

    ``max_latency_ms`` overrides the file's ``max_latency``; a live pipeline without either
    gets :data:`DEFAULT_MAX_LATENCY_MS`. A declared lookahead that does not fit the budget
    is one of the problems."""
    file = spec.file
    problems: list[Problem] = list(spec.problems)
    latency_line = spec.max_latency[1] if spec.max_latency is not None else None
    if max_latency_ms is None and spec.max_latency is not None:
        try:
            max_latency_ms = parse_latency(spec.max_latency[0])
        except ValueError as exc:
            problems.append(Problem(f"max_latency: {exc}", file, latency_line))
    nodes: dict[str, Node] = {}
    lines: dict[str, int | None] = {}
    where: dict[str, dict[str, object]] = {}  # a launch line's node: column and token of its type
    prop_lines: dict[str, dict[str, int | None]] = {}
    for ns in spec.nodes:
        if ns.name in lines:
            problems.append(Problem("node name used twice", file, ns.line, ns.name, **_prop_place(ns, None)))
            continue
        lines[ns.name] = ns.line
        where[ns.name] = _prop_place(ns, None)
        try:
            cls = registry.get(ns.type)
        except LookupError as exc:
            problems.append(Problem(str(exc.args[0]), file, ns.line, ns.name, **where[ns.name]))
            continue
        props, found = build_props(cls.Props, ns.props, node=ns.name, file=file)
        problems += [dataclasses.replace(p, **_prop_place(ns, p.prop)) for p in found]
        if props is not None:
            nodes[ns.name] = cls(props, ns.name)
            prop_lines[ns.name] = {key: line for key, (_, line) in ns.props.items()}
    problems += _file_clashes(nodes, prop_lines, file)
    named = [Link(ls.src, ls.dst, "") for ls in spec.links if ls.src in lines and ls.dst in lines]
    _, behind = _topological(list(lines), named)
    reversed_links = [Link(lk.dst, lk.src, "") for lk in named if lk.src in behind and lk.dst in behind]
    _, cyclic = _topological(sorted(behind), reversed_links)  # less the nodes that only follow a cycle
    if cyclic:  # before the pads: a cycle through a tee otherwise reads as a pad linked twice
        problems.append(Problem(f"the graph has a cycle through {', '.join(sorted(cyclic))}; pipelines must be acyclic", file))
        raise PipelineError(problems)

    linker = Linker(nodes, set(lines), file)
    linker.link_all(spec)
    problems += linker.problems
    links, used_inputs, tainted, cut_off = linker.links, linker.used_inputs, linker.tainted, linker.cut_off

    order, cyclic = _topological(list(nodes), links)
    if cyclic:  # through a group, which the check by name above cannot follow
        problems.append(Problem(f"the graph has a cycle through {', '.join(sorted(cyclic))}; pipelines must be acyclic", file))
        raise PipelineError(problems)
    idle = idle_nodes(nodes, links, used_inputs, order, skip=tainted)

    failed: set[str] = cut_off | spec.incomplete | {n for n in nodes if any(p.node == n for p in problems)}
    for name in order:  # properties first, so that a node fed by a failing one still says what is wrong with it
        if name in spec.incomplete or any(p.node == name for p in problems):
            continue
        try:
            nodes[name].check()
        except (ValueError, OSError, LookupError, ImportError) as exc:
            problems.append(Problem(_reason(exc), file, lines[name], name, **where[name]))
            failed.add(name)
    for name in order:
        node = nodes[name]
        caps: dict[str, Caps] = {}
        if name in failed or name in idle:
            continue
        for link in sorted((lk for lk in links if lk.dst == name), key=lambda lk: lk.dst_pad):
            upstream = nodes[link.src].out_caps
            if link.src in failed or upstream is None:
                failed.add(name)
                break
            why = next((f"caps filter '{f.text}': {w}" for f in link.caps if (w := f.mismatch(upstream))), None)
            why = why or node.inputs[template_of(node.inputs, link.dst_pad)].mismatch(upstream)
            if why:
                problems.append(Problem(f"cannot link '{link.src}' to pad '{link.dst_pad}': {why}", file, link.line, name, column=link.column, token=link.token))
                failed.add(name)
            caps[link.dst_pad] = upstream
        if name in failed:
            continue
        node.in_caps = caps
        try:
            node.out_caps = node.configure(caps)
        except (ValueError, OSError, LookupError, ImportError) as exc:
            problems.append(Problem(_reason(exc), file, lines[name], name, **where[name]))
            failed.add(name)
    ordered = {n: nodes[n] for n in order}
    if max_latency_ms is None and is_live(ordered):
        max_latency_ms = DEFAULT_MAX_LATENCY_MS
    if not failed and not problems:  # the lookahead needs every node configured
        late = latency_problem(ordered, links, max_latency_ms, file, latency_line)
        problems += [late] if late else []
    if problems:
        raise PipelineError(_merged(sorted(problems, key=lambda p: (p.line or 0, p.column or 0))))  # in the file's order
    groups = {name: list(group.members) for name, group in spec.groups.items()}
    record = str(spec.record[0]) if spec.record is not None and spec.record[0] else None
    return Graph(ordered, links, file, spec.description, max_latency_ms, groups, record, spec, idle)


def idle_nodes(nodes: dict[str, Node], links: list[Link], used_inputs: dict[str, set[str]], order: list[str],
               skip: set[str] = frozenset()) -> dict[str, str]:
    """The nodes that can get no frames, name to why, in topological ``order``: those with
    an always-present input pad linked nowhere (or none of their request inputs linked),
    and those fed by one of them. ``skip`` names nodes whose links failed to parse."""
    idle: dict[str, str] = {}
    for name in order:
        node = nodes[name]
        unlinked = [pad for pad in node.inputs if not pad.endswith("_%u") and pad not in used_inputs[name]]
        if name in skip:
            continue
        if unlinked:
            idle[name] = f"input pad '{unlinked[0]}' is not linked"
        elif node.inputs and not used_inputs[name]:
            idle[name] = "none of its input pads is linked"
        elif before := next((lk.src for lk in links if lk.dst == name and lk.src in idle), None):
            idle[name] = idle[before]
    return idle


def _reason(exc: Exception) -> str:
    """What a node's check or configure said; for a library that is not installed, its name."""
    return missing_module(exc) if isinstance(exc, ImportError) else str(exc)


def _prop_place(ns: NodeSpec, prop: str | None) -> dict[str, object]:
    """Column and token of a property a launch line sets (of the node's type when it sets none)."""
    if ns.column is None:
        return {}
    column, token = ns.prop_tokens.get(prop or "", (ns.column, ns.type))
    return {"column": column, "token": token}


def _merged(problems: list[Problem]) -> list[Problem]:
    """One problem for the nodes that report the very same thing about themselves (a bad
    source file that three nodes read), at the first one's line."""
    first: dict[tuple[str, str | None], int] = {}
    merged: list[Problem] = []
    for p in problems:
        key = (p.message, p.file)
        if p.node and not p.prop and key in first:
            kept = merged[first[key]]
            merged[first[key]] = dataclasses.replace(kept, also=(*kept.also, p.node), column=None, token=None)  # the names say where
            continue
        if p.node and not p.prop:
            first[key] = len(merged)
        merged.append(p)
    return merged


def file_uses(nodes: dict[str, Node]) -> list[tuple[str, str, str, str]]:
    """(``"read"`` or ``"write"``, path, node name, property) of every local file the nodes'
    properties name (those declared with ``prop(file=...)``)."""
    return [(info.file, value, name, info.name)
            for name, node in nodes.items() for info in prop_infos(type(node.props))
            if info.file and isinstance(value := getattr(node.props, info.name), str) and value and "://" not in value]


def _file_clashes(nodes: dict[str, Node], prop_lines: dict[str, dict[str, int | None]], file: str | None) -> list[Problem]:
    """A file written by one node and read or written by another (or the same) one."""
    uses = [(mode, os.path.realpath(value), value, name, key) for mode, value, name, key in file_uses(nodes)]
    reads = {path: name for mode, path, _, name, _ in reversed(uses) if mode == "read"}
    writes: dict[str, str] = {}
    problems = []
    for mode, path, value, name, key in uses:
        if mode != "write":
            continue
        if path in writes:
            problems.append(Problem(f"writes {value}, which node '{writes[path]}' writes too", file, prop_lines[name].get(key), name, key))
        elif path in reads:
            problems.append(Problem(f"would write over {value}, which node '{reads[path]}' reads", file, prop_lines[name].get(key), name, key))
        writes.setdefault(path, name)
    return problems


def parse_latency(value: object) -> float:
    """Milliseconds from 500, "500", "500ms" or "0.5s"; ValueError otherwise."""
    import re

    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*(ms|s)?\s*", str(value))
    if not m:
        raise ValueError(f"expected milliseconds like 500, 500ms or 0.5s, found {shown_value(value)}")
    return float(m.group(1)) * (1000.0 if m.group(2) == "s" else 1.0)


def _topological(names: list[str], links: list[Link]) -> tuple[list[str], set[str]]:
    indegree = {n: 0 for n in names}
    for link in links:
        indegree[link.dst] += 1
    ready = deque(n for n in names if indegree[n] == 0)
    order = []
    while ready:
        n = ready.popleft()
        order.append(n)
        for link in links:
            if link.src == n:
                indegree[link.dst] -= 1
                if indegree[link.dst] == 0:
                    ready.append(link.dst)
    return order, {n for n, d in indegree.items() if d > 0}
