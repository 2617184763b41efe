"""Recording a live run, and replaying it offline with the same output frames.

A live run depends on time in one way only: which frames are dropped (a full queue out of
a live source, a frame older than the budget) and so never reach a node. Everything else
(the windows, the selections) follows from the frames that arrive, in their order. A
recording therefore holds

* ``run.json``: the pipeline as it ran (node types, properties, links), each live source's
  caps, the budget;
* ``SOURCE.frames`` and ``SOURCE.jsonl``: every frame the source emitted, raw RGB, with its
  index, pts, time base and capture time (0.9 MB a frame at 640x480: 1.6 GB a minute at 30 fps);
* ``decisions.jsonl``: every drop, as node, pad, frame index and reason;
* ``outputs.jsonl``: a SHA-1 of every image that reached a sink, to check a replay against.

A replay runs the same graph with each recorded source replaced by the recording, every link
blocking (nothing dropped by time), and the recorded drops applied where they happened.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import queue
import threading
import time
from collections.abc import Iterator, Mapping
from fractions import Fraction
from pathlib import Path
from typing import IO, Any

import numpy as np

from ._caps import Caps
from ._capsfilter import parse_caps
from ._errors import PipelineError, Problem
from ._frame import Frame
from ._graph import Graph, build_graph
from ._node import Node
from ._props import prop, prop_infos
from ._registry import Registry
from ._spec import GroupSpec, LinkSpec, NodeSpec, PipelineSpec

FORMAT = 1
REPLAY_SOURCE = "replaysrc"
_WRITE_AHEAD = 64  # frames queued for the writer thread before a source waits for it


def digest(image: np.ndarray) -> str:
    """SHA-1 of an image's shape and bytes."""
    h = hashlib.sha1(str(image.shape).encode())
    h.update(np.ascontiguousarray(image).data)
    return h.hexdigest()


def _caps_json(caps: Caps) -> dict[str, Any]:
    return {"kind": caps.kind, "width": caps.width, "height": caps.height, "format": caps.format,
            "rate": str(caps.rate) if caps.rate else None, "meta": sorted(caps.meta), "extra": caps.extra}


def _caps_from(data: Mapping[str, Any]) -> Caps:
    rate = Fraction(data["rate"]) if data.get("rate") else None
    return Caps(kind=data["kind"], width=data["width"], height=data["height"], rate=rate, format=data["format"],
                meta=frozenset(data["meta"]), extra=dict(data["extra"]))


def check_record_folder(folder: str | Path) -> None:
    """PipelineError when ``folder`` cannot take a new recording (it holds files, or its
    parent folder is missing)."""
    path = Path(folder)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise PipelineError(Problem(f"record folder {path} is not empty; give a new folder for the recording"))
    if not path.exists() and not path.resolve().parent.is_dir():
        raise PipelineError(Problem(f"record folder's parent does not exist: {path.resolve().parent}"))


class Recorder:
    """Writes a recording of one run into ``folder`` (see the module docstring).

    ``frame`` hands a source frame to a writer thread (a source waits only when 64 frames
    are queued); ``drop`` and ``output`` append a line each, from any thread.
    """

    def __init__(self, folder: str | Path, graph: Graph, budget_ms: float | None):
        if graph.spec is None:
            raise ValueError("this graph was not built from a description, so it cannot be recorded")
        check_record_folder(folder)
        self.folder = Path(folder)
        self.folder.mkdir(exist_ok=True)
        sources = {name: _caps_json(node.out_caps) for name, node in graph.nodes.items()
                   if node.is_source() and node.out_caps is not None and node.out_caps.extra.get("live")}
        spec = graph.spec
        run = {"format": FORMAT, "budget_ms": budget_ms, "sources": sources,
               "nodes": [{"name": n.name, "type": n.type, "props": {k: v for k, (v, _) in n.props.items()}} for n in spec.nodes],
               "links": [_link_json(ls) for ls in spec.links],
               "groups": {name: g.members for name, g in spec.groups.items()}}
        (self.folder / "run.json").write_text(json.dumps(run, indent=1, default=str), encoding="utf-8")
        self._lock = threading.Lock()
        self._decisions = open(self.folder / "decisions.jsonl", "w", encoding="utf-8")
        self._outputs = open(self.folder / "outputs.jsonl", "w", encoding="utf-8")
        self._files: dict[str, tuple[IO[bytes], IO[str]]] = {
            name: (open(self.folder / f"{name}.frames", "wb"), open(self.folder / f"{name}.jsonl", "w", encoding="utf-8"))
            for name in sources}
        self._queue: queue.Queue[tuple[str, Frame] | None] = queue.Queue(_WRITE_AHEAD)
        self._writer = threading.Thread(target=self._write_frames, name="streamreen:record", daemon=True)
        self._writer.start()
        self.error: BaseException | None = None

    def frame(self, source: str, frame: Frame) -> None:
        """Record a frame a source emitted (those of sources that are not live are not kept:
        a replay reads them again)."""
        if self.error is None and source in self._files:
            self._queue.put((source, frame))

    def drop(self, node: str, pad: str, index: int | None, reason: str) -> None:
        """Record that ``node`` lost frame ``index`` on ``pad``."""
        self._line(self._decisions, {"node": node, "pad": pad, "frame": index, "reason": reason})

    def output(self, node: str, frame: Frame) -> None:
        """Record the digest of a frame that reached the sink ``node``."""
        self._line(self._outputs, {"node": node, "frame": frame.index, "sha1": digest(frame.image)})

    def _line(self, file: IO[str], data: dict[str, Any]) -> None:
        with self._lock:
            file.write(json.dumps(data) + "\n")

    def _write_frames(self) -> None:
        while (item := self._queue.get()) is not None:
            name, frame = item
            if self.error is not None:
                continue
            data, index = self._files[name]
            try:
                offset = data.tell()
                data.write(np.ascontiguousarray(frame.image).data)
                index.write(json.dumps({"index": frame.index, "pts": frame.pts, "time_base": str(frame.time_base),
                                        "capture_time": frame.capture_time, "shape": list(frame.image.shape),
                                        "offset": offset, "meta": frame.meta}, default=str) + "\n")
            except OSError as exc:  # a full disk: the run goes on, the recording says where it stopped
                self.error = exc

    def close(self) -> None:
        """Write what is queued and close every file."""
        self._queue.put(None)
        self._writer.join()
        for data, index in self._files.values():
            data.close()
            index.close()
        self._decisions.close()
        self._outputs.close()


class Recording:
    """A recording read back: its graph description, sources, drops and sink digests."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        try:
            self.run = json.loads((self.folder / "run.json").read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise PipelineError(Problem(f"{self.folder} holds no recording (no run.json); record one with record={self.folder}")) from None
        except (OSError, ValueError) as exc:
            raise PipelineError(Problem(f"cannot read the recording in {self.folder}: {exc}")) from None
        if self.run.get("format") != FORMAT:
            raise PipelineError(Problem(f"{self.folder} is a recording of format {self.run.get('format')}; this version reads {FORMAT}"))
        self.drops: dict[tuple[str, str, int | None], str] = {}
        for d in _lines(self.folder / "decisions.jsonl"):
            self.drops[(d["node"], d["pad"], d["frame"])] = d["reason"]
        self.outputs: dict[str, list[tuple[int, str]]] = {}
        for o in _lines(self.folder / "outputs.jsonl"):
            self.outputs.setdefault(o["node"], []).append((o["frame"], o["sha1"]))

    def dropped(self, node: str, pad: str, index: int, late: bool) -> bool:
        """True when the recorded run lost frame ``index`` at ``node``'s ``pad``: by
        lateness (``late``), or else in a full queue."""
        reason = self.drops.get((node, pad, index))
        return reason is not None and reason.startswith("late") == late

    def frames(self, source: str) -> Iterator[Frame]:
        """The frames ``source`` emitted, in order."""
        with open(self.folder / f"{source}.frames", "rb") as data:
            for row in _lines(self.folder / f"{source}.jsonl"):
                shape = tuple(row["shape"])
                raw = data.read(int(np.prod(shape)))
                if len(raw) < int(np.prod(shape)):
                    return  # the recording was cut off mid-frame
                image = np.frombuffer(raw, np.uint8).reshape(shape).copy()
                yield Frame(image, row["index"], row["pts"], Fraction(row["time_base"]), row["capture_time"], dict(row["meta"]))

    def compare(self, outputs: Mapping[str, list[tuple[int, str]]]) -> str | None:
        """None when ``outputs`` (node -> (frame, digest) in order) are the recorded ones,
        else what differs first."""
        for node in sorted(set(self.outputs) | set(outputs)):
            want, got = self.outputs.get(node, []), outputs.get(node, [])
            for k, (w, g) in enumerate(zip(want, got)):
                if w != g:
                    return f"{node}: output {k} (frame {g[0]}) differs from the recording's (frame {w[0]})"
            if len(want) != len(got):
                return f"{node}: {len(got)} frames reached it, against {len(want)} in the recording"
        return None

    def graph(self, registry: Registry, overrides: Mapping[str, str] | None = None) -> Graph:
        """The recorded graph with each source reading this recording, and every file it
        writes put into ``FOLDER/replay/`` unless ``overrides`` (``node.prop`` -> value)
        say otherwise."""
        reg = registry.copy()
        reg.add(ReplaySource, origin="streamreen")
        out_dir = self.folder / "replay"
        nodes = []
        for n in self.run["nodes"]:
            props = dict(n["props"])
            if n["name"] in self.run["sources"]:
                nodes.append(NodeSpec(n["name"], REPLAY_SOURCE, {"folder": (str(self.folder), None), "name": (n["name"], None)}))
                continue
            try:
                infos = prop_infos(reg.get(n["type"]).Props)
            except LookupError:
                infos = []  # build_graph says the type is unknown
            for info in infos:
                if info.file == "write" and props.get(info.name):
                    props[info.name] = str(out_dir / Path(str(props[info.name])).name)
            nodes.append(NodeSpec(n["name"], n["type"], {k: (v, None) for k, v in props.items()}))
        problems = []
        for key, value in (overrides or {}).items():
            name, _, prop_name = key.partition(".")
            spec = next((ns for ns in nodes if ns.name == name), None)
            if spec is None or not prop_name:
                problems.append(Problem(f"'{key}=' names no node property of the recording (write NODE.PROPERTY=VALUE)"))
                continue
            spec.props[prop_name] = (value, None)
        if problems:
            raise PipelineError(problems)
        if any(ns.type != REPLAY_SOURCE for ns in nodes):
            out_dir.mkdir(exist_ok=True)
        links = [LinkSpec(**{**ls, "caps": tuple(parse_caps(text) for text in ls.get("caps", ()))}) for ls in self.run["links"]]
        groups = {name: GroupSpec(name, list(members)) for name, members in self.run.get("groups", {}).items()}
        return build_graph(PipelineSpec(nodes, links, groups, file=str(self.folder / "run.json")), reg,
                           max_latency_ms=self.run.get("budget_ms"))


def _link_json(ls: LinkSpec) -> dict[str, Any]:
    """A link as ``run.json`` holds it: its caps filters as their text, without its place in the file."""
    fields = {f.name: getattr(ls, f.name) for f in dataclasses.fields(ls) if f.name not in ("line", "column", "token")}
    return {**fields, "caps": [c.text for c in ls.caps]}


def _lines(path: Path) -> Iterator[dict[str, Any]]:
    if not path.exists():
        return
    with open(path, encoding="utf-8") as f:
        for line in f:
            try:
                yield json.loads(line)
            except ValueError:  # a last line cut off by a killed run
                return


@dataclasses.dataclass
class ReplaySourceProps:
    folder: str = prop(doc="the recording's folder")
    name: str = prop(doc="the recorded source")


class ReplaySource(Node):
    """Emit the frames a live source emitted in a recorded run, as fast as they are taken.

    Capture times keep their spacing, moved to the replay's clock; a replay's latency figures
    say nothing about the recorded run's."""

    type_name = REPLAY_SOURCE
    inputs: dict[str, Caps] = {}
    Props = ReplaySourceProps

    def configure(self, caps: dict[str, Caps]) -> Caps:
        self._recording = Recording(self.props.folder)
        try:
            return _caps_from(self._recording.run["sources"][self.props.name])
        except KeyError:
            raise ValueError(f"the recording holds no source '{self.props.name}'") from None

    def generate(self) -> Iterator[Frame]:
        # capture times keep their spacing, moved to this process's clock
        shift: float | None = None
        for frame in self._recording.frames(self.props.name):
            if frame.capture_time is not None:
                if shift is None:
                    shift = time.monotonic() - frame.capture_time
                frame.capture_time += shift
            yield frame
