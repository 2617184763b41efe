"""The one-line pipeline syntax of ``streamreen launch``, after gst-launch's grammar::

    decoder location=in.mp4 ! identity ! encoder location=out.mp4
    testsrc ! tee name=t  t. ! queue ! sbs.sink_0  t.src_%u ! identity ! sbs.sink_1  sidebyside name=sbs ! nullsink
    testsrc .src ! .sink identity ! video/rgb24, width=320 ! ( queue ! nullsink )

- A node is ``TYPE key=value ...`` (spaces around ``=`` allowed); ``name=`` names it,
  anywhere among its properties.
- ``!`` links the node (or reference, or group) before it to the one after it; ``:`` does
  the same (streamreen nodes have at most one output pad, so "all matching pads" is one).
- ``name.`` refers to a named node (or group) anywhere in the line, before or after it is
  written; ``name.pad`` names one of its pads, ``name.pad1,pad2`` several (one link each,
  paired with as many on the other side); ``.pad`` is a pad of the node written next to
  it: after a node and before ``!`` its output, after ``!`` and before a node its input.
  A request pad is named by number (``src_3``) or ``src_%u`` for the next free one.
- ``! CAPS !`` puts a caps filter on the link (:mod:`streamreen._capsfilter`).
- ``( ... )`` groups nodes; a link into a group goes to its first node with a free input,
  a link out of it from its first node with a free output. A group that opens with ``!``
  links from what stands before it (``a ( ! b )``), one that ends with ``!`` to what
  follows it (``( a ! ) b``). ``( name=g ... )`` names it;
  ``bin.( ... )`` and ``pipeline.( ... )``, gst-launch's bin types, are groups too.
- Several chains may follow one another; a reference must be linked to or from something.

Every problem found is reported at once, each with its column and token.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from ._capsfilter import CapsFilter, parse_caps
from ._errors import PipelineError, Problem
from ._launch_lexer import LexError, Token, tokenize
from ._spec import GroupSpec, LinkSpec, NodeSpec, PipelineSpec
from ._suggest import did_you_mean

FILE = "<launch>"
BIN_TYPES = ("bin", "pipeline")
"""gst-launch's bin types that streamreen reads as plain groups (``bin.( ... )``)."""


@dataclass
class _End:
    """One side of a link as written: a node (index), a reference (name) or a group (index)."""

    kind: str  # "node", "ref", "group" or "bad" (a token already reported)
    key: int | str
    token: Token
    pads: tuple[str, ...] = ()
    used: bool = False  # a link goes to or from it
    linked_out: bool = False  # a link goes from it


@dataclass
class _Link:
    src: _End
    src_pads: tuple[str, ...]
    dst: _End | None = None
    dst_pads: tuple[str, ...] = ()
    caps: list[CapsFilter] = field(default_factory=list)
    token: Token | None = None
    awaiting_link: Token | None = None  # the caps filter just read: the next token must be '!' or ':'


@dataclass
class _Group:
    name: str | None
    members: list[tuple[str, int]]
    token: Token
    trailing: _Link | None = None  # '( a ! )': a link out of the group to what follows it


class _Level:
    """What one level of a line (the line, or a group's inside) has read so far."""

    def __init__(self, parser: _Parser, group: _Group | None, outer: _Level | None = None):
        self.parser = parser
        self.group = group
        self.outer = outer  # the level the group stands in
        self.started = False  # a token of this level has been read
        self.prev: _End | None = None  # what a '!' would link from
        self.pending: _Link | None = None  # a link waiting for its destination
        self.sink_pads: Token | None = None  # '.pad' after '!', waiting for its node
        self.current: NodeSpec | _Group | None = group  # what a property belongs to

    def finish(self) -> None:
        """A new chain starts: was the item before it linked as it must be?"""
        prev = self.prev
        if prev is not None and prev.kind == "ref" and not prev.used:
            self.parser.problem(prev.token, f"reference '{prev.token.text}' stands alone; link it with '!' to or from a node")
            self.parser.lone.append(prev)
        elif prev is not None and prev.kind == "node" and prev.pads and not prev.linked_out:
            self.parser.problem(prev.token, f"pad reference '.{','.join(prev.pads)}' must be followed by '!' and the node it links to")
        self.prev = None

    def arrive(self, end: _End) -> None:
        """``end`` is the next node, reference or group: the pending link's destination, or a new chain."""
        self.current = None
        if self.pending is not None:
            self.pending.dst, self.pending.dst_pads = end, (self.sink_pads.pads if self.sink_pads else end.pads)
            end.used = True
            self.parser.links.append(self.pending)
            if end.kind == "ref":
                end = _End("ref", end.key, end.token, (), used=True)  # a link from it starts at its output
            self.pending, self.sink_pads = None, None
        else:
            self.finish()
        self.prev = end

    def link(self, tok: Token) -> None:
        """``!`` or ``:``: a link from the item before, or the end of ``! caps !``. A group
        that opens with ``!`` links from the item before the group: ``a ( ! b )``."""
        self.current = None
        before = self.prev if self.prev is not None or self.started else self._before_group()
        self.started = True
        if self.pending is not None and self.pending.awaiting_link:
            self.pending.awaiting_link = None
        elif self.pending is not None or before is None:
            self.parser.problem(tok, f"'{tok.text}' must stand between two nodes")
        else:
            before.used = before.linked_out = True
            self.pending = _Link(before, before.pads, token=tok)

    def _before_group(self) -> _End | None:
        """What stands right before this level's group, free to link from, through groups
        that open one another (``a ( ( ! b ) )``); None when nothing does."""
        outer = self.outer
        if outer is None or outer.pending is not None:
            return None
        return outer.prev if outer.prev is not None or outer.started else outer._before_group()

    def caps(self, tok: Token) -> None:
        """A caps filter, which must stand between two links."""
        self.current = None
        pending = self.pending
        if pending is None or pending.awaiting_link or self.sink_pads is not None:
            self.parser.problem(tok, "a caps filter must stand between two links, as in 'testsrc ! video/x-raw ! nullsink'")
            if pending is None:
                self.finish()
                self.prev = _End("bad", 0, tok)
            return
        try:
            pending.caps.append(parse_caps(tok.text))
        except ValueError as exc:
            self.parser.problem(tok, str(exc))
        pending.awaiting_link = tok

    def pad(self, tok: Token) -> None:
        """``.pad``: an input of the node after '!', or the output of the node just read."""
        self.current = None
        pending, prev = self.pending, self.prev
        if pending is not None and self.sink_pads is None and not pending.awaiting_link:
            self.sink_pads = tok
        elif pending is None and prev is not None and prev.kind == "node" and not prev.pads:
            prev.pads, prev.token = tok.pads, tok
        else:
            self.parser.problem(tok, f"unexpected pad reference '{tok.text}': '.pad' follows a node before '!', or follows '!' before a node")

    def expect_no_caps(self, tok: Token) -> None:
        """A node, reference or group right after a caps filter, with no '!' between."""
        if self.pending is not None and self.pending.awaiting_link:
            self.parser.problem(tok, f"'{tok.text}' follows a caps filter; put '!' between them")
            self.pending.awaiting_link = None

    def end(self) -> None:
        """The level ends: nothing may be left waiting."""
        pending = self.pending
        if self.sink_pads is not None:
            self.parser.problem(self.sink_pads, "a pad reference must be followed by a node")
        elif pending is not None and pending.awaiting_link:
            self.parser.problem(pending.awaiting_link, "a caps filter must be followed by '!' and a node")
        elif pending is not None and pending.token is not None and self.group is not None:
            self.group.trailing = pending  # '( a ! ) b': the link goes on to what follows the group
        elif pending is not None and pending.token is not None:
            self.parser.problem(pending.token, f"the launch line ends with '{pending.token.text}'; a node must follow it")
        self.finish()


class _Parser:
    def __init__(self, tokens: list[Token]):
        self.tokens = tokens
        self.pos = 0
        self.nodes: list[NodeSpec] = []
        self.groups: list[_Group] = []
        self.links: list[_Link] = []
        self.problems: list[Problem] = []
        self.counts: Counter[str] = Counter()
        self.lone: list[_End] = []  # references linked to nothing, still checked for their name

    def problem(self, token: Token | None, message: str, hint: str | None = None) -> None:
        self.problems.append(Problem(message, FILE, column=token.column if token else None,
                                     token=token.text if token else None, hint=hint))

    # -- one level: the whole line, or the inside of a group --------------------------
    def sequence(self, members: list[tuple[str, int]], group: _Group | None, outer: _Level | None = None) -> None:
        """Parse tokens up to the ``)`` that closes ``group`` (or the end of the line)."""
        level = _Level(self, group, outer)
        while self.pos < len(self.tokens):
            tok = self.tokens[self.pos]
            self.pos += 1
            if tok.kind not in "!:(":  # '(' counts once its group is read: '( ( ! b ) )'
                level.started = True
            if tok.kind == ")":
                if group is not None:
                    break
                self.problem(tok, "')' without a '(' before it")
            elif tok.kind == "prop":
                self._prop(tok, level.current)
            elif tok.kind in "!:":
                level.link(tok)
            elif tok.kind == "caps":
                level.caps(tok)
            elif tok.kind == "ref" and not tok.key:
                level.pad(tok)
            else:
                level.expect_no_caps(tok)
                if tok.kind == "ref":
                    level.arrive(_End("ref", tok.key, tok, tok.pads))
                elif tok.kind == "(":
                    if tok.key and tok.key not in BIN_TYPES:
                        self.problem(tok, f"unknown bin type '{tok.key}' (a group is '( ... )', or {' or '.join(f'{b}.( ... )' for b in BIN_TYPES)})")
                    index = len(self.groups)
                    inner = _Group(None, [], tok)
                    self.groups.append(inner)
                    members.append(("group", index))
                    self.sequence(inner.members, inner, level)
                    if not inner.members:
                        self.problem(tok, "the group is empty")
                    level.arrive(_End("group", index, tok))
                    level.started = True
                    if inner.trailing is not None:
                        level.pending = inner.trailing
                else:  # a node type
                    node = NodeSpec(f"{tok.text}{self.counts[tok.text]}", tok.text, column=tok.column)
                    self.counts[tok.text] += 1
                    members.append(("node", len(self.nodes)))
                    self.nodes.append(node)
                    level.arrive(_End("node", len(self.nodes) - 1, tok))
                    level.current = node
        else:
            if group is not None:
                self.problem(group.token, "'(' is never closed with ')'")
        level.end()

    def _prop(self, tok: Token, current: NodeSpec | _Group | None) -> None:
        if isinstance(current, _Group):
            if tok.key == "name":
                current.name = tok.value
            else:
                self.problem(tok, f"a group takes only 'name', found property '{tok.key}'")
        elif current is None:
            self.problem(tok, f"property '{tok.key}={tok.value}' does not follow a node type")
        elif tok.key == "name":
            current.name = tok.value
        else:
            current.props[tok.key] = (tok.value, None)
            current.prop_tokens[tok.key] = (tok.column, tok.text)

    # -- after the whole line: names, references and links ----------------------------
    def spec(self) -> PipelineSpec:
        names = {node.name for node in self.nodes}
        group_names: list[str] = []
        counter = 0
        for group in self.groups:
            if group.name is None:
                while f"group{counter}" in names:
                    counter += 1
                group.name = f"group{counter}"
                counter += 1
            if group.name in names:
                self.problem(group.token, f"the group's name '{group.name}' is already a node's or group's")
            names.add(group.name)
            group_names.append(group.name)

        def name_of(end: _End) -> str | None:
            if end.kind == "node":
                return self.nodes[end.key].name
            if end.kind == "group":
                return group_names[end.key]
            if end.kind == "ref":
                if end.key not in names:
                    self.problem(end.token, f"node '{end.key}' does not exist", hint=did_you_mean(str(end.key), names))
                    return None
                return str(end.key)
            return None

        for end in self.lone:
            name_of(end)
        links: list[LinkSpec] = []
        for link in self.links:
            src, dst = name_of(link.src), name_of(link.dst)
            if src is None or dst is None:
                continue
            src_pads, dst_pads = link.src_pads or (None,), link.dst_pads or (None,)
            if len(src_pads) != len(dst_pads) and len(src_pads) > 1 and len(dst_pads) > 1:
                self.problem(link.token, f"links {len(src_pads)} pads to {len(dst_pads)}; give as many on both sides")
                continue
            count = max(len(src_pads), len(dst_pads))
            src_pads, dst_pads = (src_pads * count)[:count], (dst_pads * count)[:count]
            for sp, dp in zip(src_pads, dst_pads):
                links.append(LinkSpec(src, dst, sp, dp, caps=tuple(link.caps), column=link.token.column, token=link.token.text))
        groups = {
            name: GroupSpec(name, [self.nodes[i].name if kind == "node" else group_names[i] for kind, i in group.members])
            for name, group in zip(group_names, self.groups)
        }
        return PipelineSpec(nodes=self.nodes, links=links, groups=groups, file=FILE)


def parse_launch(description: str) -> PipelineSpec:
    """Parse a launch line into a :class:`PipelineSpec`; PipelineError listing every syntax
    problem (column and token of each) at once."""
    try:
        tokens = tokenize(description)
    except LexError as exc:
        raise PipelineError(Problem(f"cannot split the launch line: {exc}", FILE, column=exc.column)) from None
    parser = _Parser(tokens)
    parser.sequence([], None)
    if not parser.nodes:
        parser.problems.append(Problem("the launch line names no node", FILE))
    spec = parser.spec()
    if parser.problems:
        raise PipelineError(sorted(parser.problems, key=lambda p: p.column or 0))
    return spec
