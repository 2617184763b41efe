"""Temporal clustering of the target (paper 5.2), offline and in a sliding window.

Agglomerative and temporal: every frame starts as its own cluster; repeatedly the two
consecutive clusters with the smallest average-linkage appearance distance (the mean of
d_app over all pairs across them) are taken, and merged if both are single frames or if the
variance of d_app within the merged cluster is below the larger of the two clusters' own
variances.

Two choices, both measured on d3.mp4 against itself (354 frames, 11.8 s; the paper reports
59 clusters for 10 s and 214 for 22 s, 3 to 5 frames a cluster):

* The variance within a cluster is taken over all ordered pairs of its frames, i = j
  included (d_app = 0 there). Over distinct pairs only, every two-frame cluster has
  variance 0 and nothing can grow past two frames (196 clusters, at most 2 frames). With the
  diagonal, n equally distant frames have variance (n - 1) d^2 / n^2, which falls as the
  cluster grows, and a dissimilar frame raises it.
* ``stop="exhausted"`` (default): a pair that fails is set aside (looked at again only once
  a neighbour changes), and clustering ends when no pair can merge: 93 clusters, mean 3.8
  frames. ``stop="first-failure"`` ends at the first failing pair, as the paper words it:
  on this footage that is after a handful of merges (350 clusters of 1 frame, so frame
  selection degenerates to frame-by-frame matching).

Known weakness of "exhausted": two single frames always merge, so a frame left over at the
edge of one expression can pair with the first frame of the next, and the pair may then
join that cluster. Disallowing single-frame merges after the first failure avoids it but
degenerates like "first-failure" on real footage (350 clusters on d3.mp4).

Only blocks near the diagonal of the d_app matrix are ever read (a cluster and its two
neighbours), so :class:`Distances` computes those alone: a long video costs about
T x (cluster length) distances, not T^2.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

STOP_RULES = ("exhausted", "first-failure")
DENSE_UP_TO = 64
"""Sequences up to this length (a live window) are read as one matrix: fewer, larger reads."""


def _variance(block: np.ndarray) -> float:
    return float(block.var()) if block.size > 1 else 0.0


class Distances:
    """The symmetric distance matrix of a growing sequence of descriptors, computed only
    where it is read, and kept.

    ``distance(a, b)`` gives the (N, M) distances between the rows of ``a`` (N, D) and ``b``
    (M, D). Rows are computed :attr:`CHUNK` at a time, each to at least that width.
    """

    CHUNK = 16

    def __init__(self, distance: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
        self._distance = distance
        self._features: list[np.ndarray] = []
        self._rows: list[np.ndarray] = []  # row i: d(i, i + 1), d(i, i + 2), ... as far as known

    def __len__(self) -> int:
        return len(self._features)

    def append(self, feature: np.ndarray) -> None:
        """Add the next (D,) descriptor."""
        self._features.append(np.asarray(feature, np.float32))
        self._rows.append(np.zeros(0, np.float32))

    def drop(self, n: int) -> None:
        """Forget the first ``n`` descriptors (the next one becomes number 0)."""
        del self._features[:n], self._rows[:n]

    def block(self, a: int, b: int) -> np.ndarray:
        """The (b - a, b - a) float64 distances among descriptors a .. b - 1."""
        missing = next((i for i in range(a, b - 1) if len(self._rows[i]) < b - 1 - i), None)
        if missing is not None:
            self._compute(missing, b)
        w = b - a
        out = np.zeros((w, w))
        for i in range(a, b - 1):
            out[i - a, i - a + 1 :] = self._rows[i][: b - 1 - i]
        return out + out.T

    def _compute(self, first: int, b: int) -> None:
        """Extend rows ``first`` .. to reach column ``b`` at least, computing only what is new,
        :attr:`CHUNK` rows at a time."""
        n = len(self._features)
        last = min(n - 1, max(b - 1, first + self.CHUNK))
        end = min(n, max(b, last + self.CHUNK))
        for top in range(first, last, self.CHUNK):
            rows = range(top, min(last, top + self.CHUNK))
            known = [i + 1 + len(self._rows[i]) for i in rows]  # the first column not yet known
            start = min(known)
            if start >= end:
                continue
            d = self._distance(np.asarray(self._features[rows.start : rows.stop]), np.asarray(self._features[start:end]))
            d = np.asarray(d, np.float32)
            for i, k in zip(rows, known):
                if k < end:
                    self._rows[i] = np.concatenate([self._rows[i], d[i - top, k - start :]])


def temporal_clusters(distances: np.ndarray | Distances, stop: str = "exhausted") -> list[tuple[int, int]]:
    """Clusters of a sequence from its d_app: a (T, T) symmetric matrix or a :class:`Distances`.

    Returns [(start, end), ...] inclusive frame ranges covering 0..T-1 in order.
    """
    if stop not in STOP_RULES:
        raise ValueError(f"stop must be one of {', '.join(STOP_RULES)}, found {stop!r}")
    t = len(distances)
    if isinstance(distances, Distances) and t > DENSE_UP_TO:
        block = distances.block
    else:
        d = distances.block(0, t) if isinstance(distances, Distances) else np.asarray(distances, np.float64)
        block = lambda a, b: d[a:b, a:b]  # noqa: E731
    if t == 0:
        return []
    bounds = [(i, i) for i in range(t)]
    variances = [0.0] * t
    linkage = np.array([block(i, i + 2)[0, 1] for i in range(t - 1)], np.float64)
    blocked = np.zeros(t - 1, bool)
    while len(bounds) > 1:
        candidates = np.where(blocked, np.inf, linkage)
        k = int(np.argmin(candidates))
        if not np.isfinite(candidates[k]):
            break
        (s1, e1), (s2, e2) = bounds[k], bounds[k + 1]
        merged_var = _variance(block(s1, e2 + 1))
        single = s1 == e1 and s2 == e2
        if not (single or merged_var < max(variances[k], variances[k + 1])):
            if stop == "first-failure":
                break
            blocked[k] = True
            continue
        bounds[k : k + 2] = [(s1, e2)]
        variances[k : k + 2] = [merged_var]
        linkage = np.delete(linkage, k)
        blocked = np.delete(blocked, k)
        if k > 0:
            ps, pe = bounds[k - 1]
            linkage[k - 1] = block(ps, e2 + 1)[: pe + 1 - ps, s1 - ps :].mean()
            blocked[k - 1] = False
        if k < len(bounds) - 1:
            ns, ne = bounds[k + 1]
            linkage[k] = block(s1, ne + 1)[: e2 + 1 - s1, ns - s1 :].mean()
            blocked[k] = False
    return bounds


class WindowClusterer:
    """The same clustering over a sliding window of at most ``window`` frames.

    Feed one descriptor per frame with :meth:`push`; it returns the clusters committed by
    that frame. When the window is full, the clustering runs on it and every cluster but the
    last is committed (the last may still grow); if one cluster fills the whole window it is
    committed too, so no frame waits more than ``window`` frames. :meth:`flush` clusters and
    commits the rest. With ``window`` at least the sequence length, the result is exactly
    :func:`temporal_clusters` of the whole sequence.

    The window is counted in the frames' positions in their stream when :meth:`push` is
    given them: it is full when the held frames span ``window`` positions, however many
    of those frames were dropped on the way (a live source that the pipeline cannot keep
    up with), so that a frame never waits longer than ``window`` frame times. Pushed one
    after the other from 0, positions count the frames.

    ``distance(a, b)`` gives the (N, M) distances between descriptor rows; they are
    computed only where the clustering reads them (:class:`Distances`).
    """

    def __init__(self, window: int, distance: Callable[[np.ndarray, np.ndarray], np.ndarray], stop: str = "exhausted") -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1, found {window}")
        self.window = window
        self.stop = stop
        self._start = 0
        self._distances = Distances(distance)
        self._positions: list[int] = []

    def _take(self, clusters: list[tuple[int, int]]) -> list[tuple[int, int]]:
        end = clusters[-1][1] + 1
        committed = [(self._start + s, self._start + e) for s, e in clusters]
        self._distances.drop(end)
        del self._positions[:end]
        self._start += end
        return committed

    def _full(self) -> bool:
        return bool(self._positions) and self._positions[-1] - self._positions[0] + 1 >= self.window

    def push(self, feature: np.ndarray, position: int | None = None) -> list[tuple[int, int]]:
        """Add the next frame's (D,) descriptor, at ``position`` in its stream (default: the
        one after the last); return newly committed (start, end) clusters numbered by
        push (0 = the first frame pushed)."""
        self._distances.append(feature)
        self._positions.append(position if position is not None else (self._positions[-1] + 1 if self._positions else 0))
        committed: list[tuple[int, int]] = []
        while self._full():  # a cluster left after the cut may still fill the window, where frames were skipped
            clusters = temporal_clusters(self._distances, self.stop)
            committed += self._take(clusters[:-1] or clusters)
        return committed

    def flush(self) -> list[tuple[int, int]]:
        """Cluster and commit every frame still held."""
        if not len(self._distances):
            return []
        return self._take(temporal_clusters(self._distances, self.stop))
