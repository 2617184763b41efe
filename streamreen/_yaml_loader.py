"""Reading YAML pipeline files, with the line of every value kept for error messages.

The file is read with PyYAML's safe loader only: plain data, no Python objects. Format::

    description: what the pipeline does
    params:
      input: {help: the video to read}              # no default: required
      output: {default: out.mp4, help: the file to write}
    nodes:
      src: {type: decoder, location: "${input}"}
      enc: {type: encoder, location: "${output}"}
    groups:                                         # optional, as a launch line's ( ... )
      out: [enc]
    links:
      - src -> out                                  # or "a -> b -> c", "t.src_0 -> sbs.sink_%u"
      - src -> video/rgb24, width=640 -> enc        # a caps filter on the link
      - {from: a, to: b, policy: drop-oldest, size: 2, caps: "video/x-raw, height=480"}
    max_latency: 500ms                              # optional run settings, which may be
    record: "${record}"                             # ${parameters}: live budget, record folder
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ._capsfilter import CapsFilter, looks_like_caps, parse_caps
from ._errors import PipelineError, Problem, shown_value
from ._spec import LINK_POLICIES, GroupSpec, LinkSpec, NodeSpec, ParamSpec, PipelineSpec
from ._suggest import did_you_mean

_TOP_KEYS = ("description", "params", "nodes", "groups", "links", "max_latency", "record")
_LINK_KEYS = ("from", "to", "policy", "size", "caps")
_SETTINGS = ("max_latency", "record")  # run settings a parameter may give
_PARAM_KEYS = ("help", "default")
_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")
MAX_EXPANSION = 100_000
"""Values (nodes, and characters of text) that aliases may add to a file beyond its own size."""
_KINDS = {yaml.MappingNode: "a mapping", yaml.SequenceNode: "a list"}


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


class _Reader:
    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []
        self._loader = yaml.SafeLoader("")

    def problem(self, message: str, line: int | None, node: str | None = None, prop: str | None = None, hint: str | None = None) -> None:
        self.problems.append(Problem(message, self.file, line, node, prop, hint))

    def value(self, node: yaml.Node) -> Any:
        return self._loader.construct_object(node, deep=True)

    def shown(self, node: yaml.Node) -> str:
        """What a message says was found: the kind of a collection, or a scalar cut short."""
        return _KINDS.get(type(node)) or shown_value(self.value(node))

    def mapping(self, node: yaml.Node, what: str) -> list[tuple[str, yaml.Node, int]]:
        if not isinstance(node, yaml.MappingNode):
            self.problem(f"{what} must be a mapping, found {self.shown(node)}", _line(node))
            return []
        items = []
        seen: set[str] = set()
        for key_node, value_node in node.value:
            key = str(self.value(key_node))
            if key in seen:
                self.problem(f"duplicate key '{key}' in {what}", _line(key_node))
            seen.add(key)
            items.append((key, value_node, _line(key_node)))
        return items


def load_yaml(path: str | Path) -> PipelineSpec:
    """Parse a pipeline file into a :class:`PipelineSpec`. Unreadable or malformed files raise
    PipelineError; other problems are kept in ``spec.problems`` for validation to report."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PipelineError(Problem(f"pipeline file not found: {file}")) from None
    except IsADirectoryError:
        raise PipelineError(Problem(f"{file} is a folder, not a pipeline file; 'streamreen run --list {file}' lists the pipelines in it")) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PipelineError(Problem(f"cannot read pipeline file {file}: {exc}")) from None
    return parse_yaml(text, file)


def parse_yaml(text: str, file: str = "<string>") -> PipelineSpec:
    """Parse pipeline YAML text (see the module docstring); problems go to ``spec.problems``."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        _check_expansion(root, len(text), file)
        if root is not None:  # refuse tags the safe loader cannot construct (``!!python/...``) here, with their line
            yaml.SafeLoader("").construct_object(root, deep=True)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark else None
        reason = getattr(exc, "problem", None) or str(exc)
        raise PipelineError(Problem(f"not valid YAML: {reason}", file, line)) from None
    r = _Reader(file)
    if root is None:
        raise PipelineError(Problem("the pipeline file is empty; it needs 'nodes' and 'links'", file))
    if not isinstance(root, yaml.MappingNode):
        raise PipelineError(Problem(f"the pipeline file must be a mapping with 'nodes' and 'links', found {r.shown(root)}", file, _line(root)))
    spec = PipelineSpec(nodes=[], links=[], file=file)
    sections: dict[str, yaml.Node] = {}
    for key, value_node, line in r.mapping(root, "the pipeline file"):
        if key not in _TOP_KEYS:
            r.problem(f"unknown section '{key}' (expected {', '.join(_TOP_KEYS)})", line, hint=did_you_mean(key, _TOP_KEYS))
        else:
            sections[key] = value_node
    if "description" in sections:
        if isinstance(sections["description"], yaml.ScalarNode):
            spec.description = str(r.value(sections["description"]) or "").strip()
        else:
            r.problem(f"'description' must be text, found {r.shown(sections['description'])}", _line(sections["description"]))
    for key in _SETTINGS:
        if key in sections:
            setattr(spec, key, (r.value(sections[key]), _line(sections[key])))
    if "params" in sections:
        _read_params(r, sections["params"], spec)
    if "nodes" not in sections:
        r.problem("the pipeline has no 'nodes' section", None)
    else:
        _read_nodes(r, sections["nodes"], spec)
    if "groups" in sections:
        _read_groups(r, sections["groups"], spec)
    if "links" in sections:
        _read_links(r, sections["links"], spec)
    elif len(spec.nodes) > 1:
        r.problem("the pipeline has several nodes but no 'links' section", None)
    spec.problems = r.problems
    return spec


def _check_expansion(root: yaml.Node | None, size: int, file: str) -> None:
    """PipelineError when aliases make the document much larger than its text (an alias
    bomb: a few hundred bytes that expand to billions of values), or refer to themselves."""
    budget = size + MAX_EXPANSION
    cost: dict[int, int] = {}
    open_nodes: set[int] = set()

    def expanded(node: yaml.Node) -> int:
        key = id(node)
        if key in cost:
            return cost[key]
        if key in open_nodes:
            raise PipelineError(Problem("an alias refers to the value that holds it", file, _line(node)))
        open_nodes.add(key)
        if isinstance(node, yaml.ScalarNode):
            total = 1 + len(node.value)
        else:
            children = [c for pair in node.value for c in pair] if isinstance(node, yaml.MappingNode) else node.value
            total = 1
            for child in children:
                total += expanded(child)
                if total > budget:
                    raise PipelineError(Problem(f"aliases expand this file beyond {MAX_EXPANSION:,} values more than "
                                                f"it holds; refused (an alias bomb?)", file, _line(node)))
        open_nodes.discard(key)
        cost[key] = total
        return total

    if root is not None:
        expanded(root)


def _read_params(r: _Reader, node: yaml.Node, spec: PipelineSpec) -> None:
    for name, value_node, line in r.mapping(node, "'params'"):
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            r.problem(f"parameter name '{name}' must be a plain identifier", line)
            continue
        if not isinstance(value_node, yaml.MappingNode):
            r.mapping(value_node, f"parameter '{name}'")  # says so, once
            continue
        fields = dict((k, (v, ln)) for k, v, ln in r.mapping(value_node, f"parameter '{name}'"))
        for key, (_, ln) in fields.items():
            if key not in _PARAM_KEYS:
                r.problem(f"parameter '{name}': unknown key '{key}' (expected help, default)", ln, hint=did_you_mean(key, _PARAM_KEYS))
        if "help" not in fields:
            r.problem(f"parameter '{name}' needs a 'help' text", line)
        help_text = str(r.value(fields["help"][0])) if "help" in fields else ""
        required = "default" not in fields
        default = None if required else r.value(fields["default"][0])
        spec.params[name] = ParamSpec(name, help_text, default, required, line)


def _read_nodes(r: _Reader, node: yaml.Node, spec: PipelineSpec) -> None:
    items = r.mapping(node, "'nodes'")
    if isinstance(node, yaml.MappingNode) and not items:
        r.problem("'nodes' is empty: a pipeline needs at least a source and a sink", _line(node))
    for name, value_node, line in items:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_-]*", name):
            r.problem(f"node name '{name}' must start with a letter and hold only letters, digits, _ and -", line)
            continue
        if not isinstance(value_node, yaml.MappingNode):
            r.mapping(value_node, f"node '{name}'")  # says so, once
            continue
        props: dict[str, tuple[Any, int | None]] = {}
        type_name = None
        for key, prop_node, prop_line in r.mapping(value_node, f"node '{name}'"):
            if key == "type":
                type_name = str(r.value(prop_node))
            else:
                props[key] = (r.value(prop_node), _line(prop_node))
        if type_name is None:
            r.problem("has no 'type'", line, node=name)
            continue
        spec.nodes.append(NodeSpec(name, type_name, props, line))


def _endpoint(text: str) -> tuple[str, str | None]:
    name, _, pad = text.strip().partition(".")
    return name, (pad or None)


def _read_groups(r: _Reader, node: yaml.Node, spec: PipelineSpec) -> None:
    for name, value_node, line in r.mapping(node, "'groups'"):
        members = r.value(value_node)
        if not isinstance(members, list) or not members or not all(isinstance(m, str) for m in members):
            r.problem(f"group '{name}' must list its nodes (or groups), like [a, b], found {shown_value(members)}", line)
            continue
        if any(ns.name == name for ns in spec.nodes):
            r.problem(f"group '{name}' has the name of a node", line)
            continue
        spec.groups[name] = GroupSpec(name, members, line)


def _caps(r: _Reader, text: str, line: int) -> tuple[CapsFilter, ...]:
    try:
        return (parse_caps(text),)
    except ValueError as exc:
        r.problem(f"caps filter '{text.strip()}': {exc}", line)
        return ()


def _chain(r: _Reader, text: str, line: int, spec: PipelineSpec) -> None:
    """``a -> b -> c``, with caps filters between nodes (``a -> video/x-raw -> b``)."""
    parts = [p.strip() for p in text.split("->")]
    ends = [i for i, p in enumerate(parts) if not looks_like_caps(p)]
    if len(parts) < 2 or not all(parts) or len(ends) < 2 or ends[0] != 0 or ends[-1] != len(parts) - 1:
        r.problem(f"a link reads 'a -> b' (caps filters only between two nodes), found {shown_value(text)}", line)
        return
    for a, b in zip(ends, ends[1:]):
        (src, sp), (dst, dp) = _endpoint(parts[a]), _endpoint(parts[b])
        caps = tuple(f for p in parts[a + 1 : b] for f in _caps(r, p, line))
        spec.links.append(LinkSpec(src, dst, sp, dp, line=line, caps=caps))


def _read_links(r: _Reader, node: yaml.Node, spec: PipelineSpec) -> None:
    if not isinstance(node, yaml.SequenceNode):
        r.problem("'links' must be a list", _line(node))
        return
    for item in node.value:
        line = _line(item)
        if isinstance(item, yaml.ScalarNode):
            _chain(r, str(r.value(item)), line, spec)
            continue
        if not isinstance(item, yaml.MappingNode):
            r.mapping(item, "a link")  # says so, once
            continue
        fields = {k: (r.value(v), ln) for k, v, ln in r.mapping(item, "a link")}
        for key, (_, ln) in fields.items():
            if key not in _LINK_KEYS:
                r.problem(f"unknown link key '{key}' (expected {', '.join(_LINK_KEYS)})", ln, hint=did_you_mean(key, _LINK_KEYS))
        if "from" not in fields or "to" not in fields:
            r.problem("a link needs 'from' and 'to'", line)
            continue
        policy = fields.get("policy", (None, None))[0]
        if policy is not None and policy not in LINK_POLICIES:
            r.problem(f"link policy must be one of {', '.join(LINK_POLICIES)}, found {shown_value(policy)}", line, hint=did_you_mean(str(policy), LINK_POLICIES))
        size = fields.get("size", (None, None))[0]
        if size is not None and (not isinstance(size, int) or isinstance(size, bool) or size < 1):
            r.problem(f"link size must be a whole number of at least 1, found {shown_value(size)}", line)
        caps = _caps(r, str(fields["caps"][0]), line) if "caps" in fields else ()
        (src, sp), (dst, dp) = _endpoint(str(fields["from"][0])), _endpoint(str(fields["to"][0]))
        spec.links.append(LinkSpec(src, dst, sp, dp, policy, size, line, caps))


def substitute(spec: PipelineSpec, values: dict[str, str]) -> PipelineSpec:
    """Replace ``${name}`` in property values by parameter values (command line, then default).

    A value that is exactly ``${name}`` takes the parameter's value unchanged (typed); a
    value that only contains it takes its text. Raises PipelineError for unknown parameters
    and missing required ones, with every problem already in ``spec.problems``.
    """
    problems: list[Problem] = spec.problems
    for key in values:
        if key not in spec.params:
            known = ", ".join(spec.params) or "none"
            problems.append(Problem(f"unknown parameter '{key}' (this pipeline takes: {known})", spec.file, hint=did_you_mean(key, spec.params)))
    resolved: dict[str, Any] = {}
    for name, param in spec.params.items():
        if name in values:
            resolved[name] = values[name]
        elif param.required:
            problems.append(Problem(f"missing required parameter '{name}': {param.help}; pass {name}=VALUE", spec.file, param.line))
        else:
            resolved[name] = param.default
    for key in _SETTINGS:
        if getattr(spec, key) is None:
            continue
        value, line = getattr(spec, key)
        if isinstance(value, str) and "${" in value:
            whole = _REF.fullmatch(value)
            if whole and whole.group(1) in resolved:
                value = resolved[whole.group(1)]
            elif whole:
                problems.append(Problem(f"{key} refers to unknown parameter '{value}'", spec.file, line))
        setattr(spec, key, (value, line))
    for node in spec.nodes:
        for key, (value, line) in list(node.props.items()):
            if not isinstance(value, str) or "${" not in value:
                continue
            refs = _REF.findall(value)
            unknown = [ref for ref in refs if ref not in spec.params]
            for ref in unknown:
                problems.append(Problem(f"refers to unknown parameter '${{{ref}}}'", spec.file, line, node.name, key, did_you_mean(ref, spec.params)))
            if unknown or any(ref not in resolved for ref in refs):
                spec.incomplete.add(node.name)
                continue
            whole = _REF.fullmatch(value)
            if whole:
                node.props[key] = (resolved[whole.group(1)], line)
            else:
                node.props[key] = (_REF.sub(lambda m: str(resolved[m.group(1)]), value), line)
    return spec
