"""The one-line pipeline syntax of ``streamreen launch``, after gst-launch::

    decoder location=in.mp4 ! identity ! encoder location=out.mp4
    testsrc ! tee name=t ! queue ! sbs.sink_0  t. ! identity ! sbs.sink_1  sidebyside name=sbs ! nullsink

Nodes are ``TYPE key=value ...`` joined by ``!``. ``name=`` names a node so that ``name.``
(its output) or ``name.pad`` (one of its inputs) can start or end another chain.
"""

from __future__ import annotations

import shlex
from collections import Counter

from ._errors import PipelineError, Problem
from ._spec import LinkSpec, NodeSpec, PipelineSpec


def parse_launch(description: str) -> PipelineSpec:
    """Parse a launch line into a :class:`PipelineSpec`; PipelineError on bad syntax."""
    file = "<launch>"
    lexer = shlex.shlex(description, posix=True, punctuation_chars="!")  # a quoted '!' stays in its value
    lexer.whitespace_split = True
    try:
        tokens = [part for token in lexer for part in (list(token) if set(token) == {"!"} else [token])]
    except ValueError as exc:
        raise PipelineError(Problem(f"cannot split the launch line: {exc}", file)) from None
    nodes: list[NodeSpec] = []
    links: list[LinkSpec] = []
    counts: Counter[str] = Counter()
    prev: tuple[str, str | None] | None = None  # (node name, output pad) a '!' links from
    pending_link = False
    current: NodeSpec | None = None
    problems: list[Problem] = []

    for pos, token in enumerate(tokens, 1):
        if token == "!":
            if prev is None or pending_link:
                problems.append(Problem(f"token {pos}: '!' must stand between two nodes", file))
            pending_link = True
            current = None
            continue
        if "=" in token and not token.startswith("="):
            key, _, value = token.partition("=")
            if current is None:
                problems.append(Problem(f"token {pos}: property '{token}' does not follow a node type", file))
            elif key == "name":
                old = current.name
                current.name = value
                for link in links:
                    link.src = value if link.src == old else link.src
                    link.dst = value if link.dst == old else link.dst
                prev = (value, None)
            else:
                current.props[key] = (value, None)
            continue
        if "." in token:  # a reference to a named node
            name, _, pad = token.partition(".")
            if pending_link and prev is not None:
                links.append(LinkSpec(prev[0], name, prev[1], pad or None))
                prev = (name, None)
            else:
                prev = (name, pad or None)
            pending_link = False
            current = None
            continue
        name = f"{token}{counts[token]}"
        counts[token] += 1
        current = NodeSpec(name, token)
        nodes.append(current)
        if pending_link and prev is not None:
            links.append(LinkSpec(prev[0], name, prev[1], None))
        prev = (name, None)
        pending_link = False
    if pending_link:
        problems.append(Problem("the launch line ends with '!'; a node must follow it", file))
    if not nodes:
        problems.append(Problem("the launch line names no node", file))
    if problems:
        raise PipelineError(problems)
    return PipelineSpec(nodes=nodes, links=links, file=file)
