"""Nodes of the matching step: ``features``, ``clusterer``, ``matcher``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from streamreen import Caps, Frame, Node, check_output_folder, prop, write_atomic
from streamreen_io import SourceFile

from ..layout import inter_ocular
from ..srcdb.features import FeatureExtractor
from ..srcdb.nodes import TRACKED, DatabaseNode, DbProps
from ..track.nodes import Tracking
from .clustering import STOP_RULES, WindowClusterer
from .distance import DistanceIndex, appearance_distance, bin_weights
from .gaze import gaze_distance, iris_positions
from .regions import NAMES, PARTS, RegionDistances
from .selection import SPREAD_FLOOR, RunningStats, Selection, expression_distance, expression_vectors, select_frame

REGION_MODES = ("whole", "split")
ALL_LANDMARKS = np.arange(68)

@dataclass
class FeaturesProps(DbProps):
    pass


class Features(DatabaseNode):
    """Align each tracked frame to the source's reference shape and compute its LBP descriptor.

    Adds ``lbp`` ((2625,) float32) and ``aligned_landmarks`` ((68, 2) float32, reference
    coordinates) to frames with a face; frames without pass unchanged.
    """

    type_name = "features"
    inputs = {"sink": Caps(meta=TRACKED)}
    provides = frozenset({"lbp", "aligned_landmarks"})
    Props = FeaturesProps

    def start(self) -> None:
        super().start()
        self._extractor = FeatureExtractor(self.db.reference)

    def process(self, frame: Frame, pad: str) -> Frame:
        out = frame.replace()
        if frame.meta.get("face"):
            gray = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
            out.meta["lbp"], out.meta["aligned_landmarks"] = self._extractor.describe(gray, frame.meta["landmarks"])
        else:
            out.meta["lbp"] = out.meta["aligned_landmarks"] = None
        return out


@dataclass
class ClustererProps:
    window: int = prop(0, min=0, doc="frames in the sliding lookahead window; 0: offline, the whole video at its end (up to held_mb of pictures)")
    held_mb: int = prop(2048, min=1, doc="offline: megabytes of pictures held at most; a longer target is clustered in windows of that many frames (clusters change only at window ends)")
    stop: str = prop("exhausted", choices=STOP_RULES, doc="end when no pair can merge (exhausted) or at the first pair that fails (first-failure, the paper's wording)")


class Clusterer(Node):
    """Split the target into consecutive clusters of similar expression (paper 5.2).

    Adds ``cluster`` (id), ``cluster_start``, ``cluster_end`` and ``cluster_center`` (frame
    indices) to frames with a face. Frames of a cluster leave together once it is
    committed; a frame without a face ends the clusters before it and passes with
    ``cluster=None``. With ``window=W`` no frame waits more than W frame times (the window
    spans W frame numbers, so a live source's dropped frames shorten it, not lengthen the
    wait); offline, no more than ``held_mb`` of pictures wait.
    """

    type_name = "clusterer"
    inputs = {"sink": Caps(meta=frozenset({"lbp"}))}
    provides = frozenset({"cluster", "cluster_start", "cluster_end", "cluster_center"})
    Props = ClustererProps
    drop_late = False

    def configure(self, caps: dict[str, Caps]) -> Caps:
        sink = caps["sink"]
        self._total = sink.extra.get("frames")
        self._frame_bytes = sink.width * sink.height * 3 if sink.width and sink.height else None
        return super().configure(caps)

    def _window_frames(self, frame_bytes: int | None) -> int:
        if self.props.window:
            return self.props.window
        return max(2, self.props.held_mb * 2**20 // frame_bytes) if frame_bytes else 10**9

    def lookahead(self) -> int:
        return min(int(getattr(self, "_total", None) or 10**6), self._window_frames(getattr(self, "_frame_bytes", None)))

    def start(self) -> None:
        self._weights = bin_weights()
        self._held: list[Frame] = []
        self._next_id = 0
        self._window = self._new_window()

    def _new_window(self) -> WindowClusterer:
        distance = lambda a, b: appearance_distance(a, b, self._weights)  # noqa: E731
        return WindowClusterer(self._window_frames(self._frame_bytes), distance, self.props.stop)

    def _release(self, clusters: list[tuple[int, int]]) -> list[Frame]:
        out = []
        for start, end in clusters:
            frames, self._held = self._held[: end - start + 1], self._held[end - start + 1 :]
            first, last = frames[0].index, frames[-1].index
            centre = frames[(len(frames) - 1) // 2].index
            for f in frames:
                g = f.replace()
                g.meta.update(cluster=self._next_id, cluster_start=first, cluster_end=last, cluster_center=centre)
                out.append(g)
            self._next_id += 1
        return out

    def process(self, frame: Frame, pad: str) -> list[Frame]:
        if frame.meta.get("lbp") is None:
            out = self._release(self._window.flush())
            self._window = self._new_window()
            g = frame.replace()
            g.meta.update(cluster=None, cluster_start=None, cluster_end=None, cluster_center=None)
            return out + [g]
        if self._frame_bytes is None:  # the caps gave no size: the first picture's
            self._frame_bytes = frame.image.nbytes
            self._window = self._new_window()
        self._held.append(frame)
        return self._release(self._window.push(frame.meta["lbp"], frame.index))

    def flush(self) -> list[Frame]:
        return self._release(self._window.flush())


@dataclass
class MatcherProps(DbProps):
    tau: float = prop(0.8, min=0, doc="weight of the motion distance against the appearance distance (paper: 0.8)")
    kappa: float = prop(1.0, min=0, doc="weight of the expression distance: landmark measures as deviations from each person's mean (not in the paper; 0: the paper's metric)")
    regions: str = prop("split", choices=REGION_MODES, doc="one source frame per cluster for the whole face, or one for the eyes and brows and one for the mouth (split; not in the paper)")
    gaze: float = prop(0.5, min=0, doc="weight of the iris-position distance in the eyes' (or the whole face's) selection (not in the paper; 0: none)")
    report: str = prop("", doc="write the clusters and selections as JSON to this file", file="write")


class Matcher(DatabaseNode):
    """Select one source frame per target cluster by appearance, motion and expression.

    Appearance and motion are the paper's (5.2); the expression term (``kappa``) is our
    addition (docs/matching.md).

    Adds ``source_frame`` (the selected frame's index in the source video) and ``selection``
    (cluster id, centre, distances) to every frame of a cluster. With ``regions=split``,
    ``source_frame`` and the selection's distances are the eyes', and the selection's
    ``mouth`` holds the mouth's source frame and distances (docs/matching.md). ``report=FILE`` (or
    ``streamreen run --report``) writes every cluster's start, end, centre, selected source
    frame and distances, with the parameters, as JSON.
    """

    type_name = "matcher"
    inputs = {"sink": Caps(meta=frozenset({"lbp", "landmarks", "aligned_landmarks", "cluster"}))}
    provides = frozenset({"source_frame", "selection"})
    Props = MatcherProps
    drop_late = False

    def check(self) -> None:
        super().check()
        if self.props.report:
            check_output_folder(self.props.report, "report")

    def configure(self, caps: dict[str, Caps]) -> Caps:
        tracking, target = caps["sink"].fact(Tracking), caps["sink"].fact(SourceFile)
        self._causal = tracking is not None and tracking.mode == "causal"
        self._target = target.location if target else None
        return super().configure(caps)

    def start(self) -> None:
        super().start()
        split = self.props.regions == "split"
        self._index = RegionDistances(self.db.features) if split else DistanceIndex(self.db.features, bin_weights())
        self._parts = [(name, PARTS[name].landmarks, list(PARTS[name].measures)) for name in NAMES] if split else [("whole", ALL_LANDMARKS, slice(None))]
        source_landmarks, self._positions = self.db.matching_shapes(self._causal)
        self._source_gaze = None
        if self.props.gaze > 0:
            self._source_gaze = np.array([iris_positions(cv2.cvtColor(self.db.image(i), cv2.COLOR_RGB2GRAY), lm)
                                          for i, lm in enumerate(source_landmarks)])
        self._scale = 1.0 / float(inter_ocular(self.db.reference))
        source_expr = expression_vectors(source_landmarks)
        mean = source_expr.mean(0)
        self._spread = np.maximum(source_expr.std(0), SPREAD_FLOOR)
        self._source_dev = (source_expr - mean) / self._spread
        self._target_stats = RunningStats(mean, self._spread)
        self._cluster: list[tuple[Frame, dict[str, np.ndarray], np.ndarray | None]] = []
        # mean positions of C^(k-1), and each part's source frame selected for it
        self._previous: tuple[np.ndarray, dict[str, int]] | None = None
        self.clusters: list[dict[str, Any]] = []
        """Every cluster's selection, for the ``report`` property or ``streamreen run --report``
        (kept only when one is asked for, so that a long live run's memory does not grow)."""

    def process(self, frame: Frame, pad: str) -> list[Frame]:
        if frame.meta.get("cluster") is None:
            self._previous = None  # a stretch without a face breaks the motion chain
            g = frame.replace()
            g.meta.update(source_frame=None, selection=None)
            return [g]
        rows = self._index.query(frame.meta["lbp"])
        rows = {name: r[0] for name, r in rows.items()} if isinstance(rows, dict) else {"whole": rows[0]}
        gaze = None
        if self._source_gaze is not None:
            gaze = iris_positions(cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY), frame.meta["landmarks"])
        self._cluster.append((frame, rows, gaze))
        if frame.index < frame.meta["cluster_end"]:
            return []
        return self._select()

    def _select(self) -> list[Frame]:
        frames = [f for f, _, _ in self._cluster]
        rows = {name: np.stack([r[name] for _, r, _ in self._cluster]) for name, _, _ in self._parts}
        gazes = [g for _, _, g in self._cluster if g is not None]
        self._cluster = []
        mean_positions = np.mean([f.meta["aligned_landmarks"] for f in frames], axis=0) * self._scale
        target_z = None
        if self.props.kappa > 0:
            target_expr = expression_vectors(np.array([f.meta["landmarks"] for f in frames]))
            self._target_stats.add(target_expr)
            stats = self._target_stats
            target_z = (target_expr.mean(0) - stats.mean) / stats.spread
        gaze = None
        if gazes and not np.isnan(gazes).all():
            gaze = gaze_distance(np.nanmean(gazes, 0), self._source_gaze)
        chosen: dict[str, Selection] = {}
        for name, landmarks, measures in self._parts:
            v_target = previous = None
            if self._previous is not None:
                v_target = (mean_positions - self._previous[0])[landmarks]
                previous = self._previous[1][name]
            expression = None if target_z is None else expression_distance(target_z[measures], self._source_dev[:, measures])
            chosen[name] = select_frame(rows[name], v_target, self._positions[:, landmarks], previous, self.props.tau, expression,
                                        self.props.kappa, None if name == "mouth" else gaze, self.props.gaze)
        self._previous = (mean_positions, {name: c.source for name, c in chosen.items()})
        meta = frames[0].meta
        first, *rest = chosen.values()
        info = {"cluster": meta["cluster"], "start": meta["cluster_start"], "end": meta["cluster_end"], "center": meta["cluster_center"],
                "shot": meta.get("shot"), "face_ids": sorted({f.meta["face_id"] for f in frames if f.meta.get("face_id") is not None}),
                **self._selection_info(first)}
        if rest:
            info["mouth"] = self._selection_info(rest[0])
        if self.props.report or self.reporting:
            self.clusters.append(info)
        out = []
        for f in frames:
            g = f.replace()
            g.meta.update(source_frame=info["source_frame"], selection=info)
            out.append(g)
        return out

    def _selection_info(self, chosen: Selection) -> dict[str, Any]:
        def rounded(x: float | None) -> float | None:
            return None if x is None else round(x, 6)

        info = {"source_frame": int(self.db.indices[chosen.source]), "appearance": rounded(chosen.appearance),
                "motion": rounded(chosen.motion), "expression": rounded(chosen.expression), "total": rounded(chosen.total)}
        if chosen.gaze is not None:
            info["gaze"] = rounded(chosen.gaze)
        return info

    def flush(self) -> list[Frame]:
        return self._select() if self._cluster else []

    def report(self) -> dict[str, Any]:
        """The clusters and selections so far, with the parameters."""
        return {
            "parameters": {"tau": self.props.tau, "kappa": self.props.kappa, "regions": self.props.regions, "gaze": self.props.gaze, "db": self.props.db, "source": self.props.source or self.db.header.get("source"),
                           "target": self._target, "reference_frame": self.db.header.get("reference_frame"), "source_frames": len(self.db)},
            "clusters": list(self.clusters),
            "followed": followed(self.clusters),
        }

    def stop(self) -> None:
        if self.props.report and hasattr(self, "clusters"):
            write_atomic(self.props.report, json.dumps(self.report(), indent=1))


def followed(clusters: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per shot (the tracker's ``shot``): its first and last reenacted frame and the ids of
    the faces followed in it (the tracker's ``face_id``; ids start again after each cut)."""
    shots: dict[Any, dict[str, Any]] = {}
    for c in clusters:
        s = shots.setdefault(c.get("shot"), {"shot": c.get("shot"), "start": c["start"], "end": c["end"], "face_ids": set()})
        s["start"], s["end"] = min(s["start"], c["start"]), max(s["end"], c["end"])
        s["face_ids"].update(c.get("face_ids", []))
    return [{**s, "face_ids": sorted(s["face_ids"])} for s in shots.values()]
