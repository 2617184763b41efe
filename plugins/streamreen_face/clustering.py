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
"""

from __future__ import annotations

import numpy as np

STOP_RULES = ("exhausted", "first-failure")


def _variance(block: np.ndarray) -> float:
    return float(block.var()) if block.size > 1 else 0.0


def temporal_clusters(distances: np.ndarray, stop: str = "exhausted") -> list[tuple[int, int]]:
    """Clusters of a sequence from its (T, T) symmetric d_app matrix.

    Returns [(start, end), ...] inclusive frame ranges covering 0..T-1 in order.
    """
    if stop not in STOP_RULES:
        raise ValueError(f"stop must be one of {', '.join(STOP_RULES)}, found {stop!r}")
    d = np.asarray(distances, np.float64)
    t = len(d)
    if t == 0:
        return []
    bounds = [(i, i) for i in range(t)]
    variances = [0.0] * t
    linkage = np.array([d[i, i + 1] for i in range(t - 1)], np.float64)
    blocked = np.zeros(t - 1, bool)
    while len(bounds) > 1:
        candidates = np.where(blocked, np.inf, linkage)
        k = int(np.argmin(candidates))
        if not np.isfinite(candidates[k]):
            break
        (s1, e1), (s2, e2) = bounds[k], bounds[k + 1]
        merged_var = _variance(d[s1 : e2 + 1, s1 : e2 + 1])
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
            linkage[k - 1] = d[ps : pe + 1, s1 : e2 + 1].mean()
            blocked[k - 1] = False
        if k < len(bounds) - 1:
            ns, ne = bounds[k + 1]
            linkage[k] = d[s1 : e2 + 1, ns : ne + 1].mean()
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

    ``distance(a, b)`` gives the (N, M) distances between descriptor rows; ``pairwise(x)``
    the symmetric (N, N) matrix (default: ``distance(x, x)``). Distances are computed only
    when a clustering is due, for the frames not yet measured.
    """

    def __init__(self, window: int, distance, stop: str = "exhausted", pairwise=None) -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1, found {window}")
        self.window = window
        self.stop = stop
        self._distance = distance
        self._pairwise = pairwise or (lambda x: distance(x, x))
        self._start = 0
        self._features: list[np.ndarray] = []
        self._matrix = np.zeros((0, 0), np.float32)

    def _measured(self) -> np.ndarray:
        """The distance matrix of every held frame, extended for frames not yet measured."""
        done, n = len(self._matrix), len(self._features)
        if done == n:
            return self._matrix
        feats = np.asarray(self._features, np.float32)
        if done == 0:
            self._matrix = np.asarray(self._pairwise(feats), np.float32)
            return self._matrix
        grown = np.zeros((n, n), np.float32)
        grown[:done, :done] = self._matrix
        rows = self._distance(feats[done:], feats)
        grown[done:, :] = rows
        grown[:, done:] = rows.T
        self._matrix = grown
        return grown

    def _take(self, clusters: list[tuple[int, int]]) -> list[tuple[int, int]]:
        end = clusters[-1][1] + 1
        committed = [(self._start + s, self._start + e) for s, e in clusters]
        self._features = self._features[end:]
        self._matrix = self._matrix[end:, end:]
        self._start += end
        return committed

    def push(self, feature: np.ndarray) -> list[tuple[int, int]]:
        """Add the next frame's (D,) descriptor; return newly committed (start, end) clusters
        in absolute frame numbers (0 = the first frame pushed)."""
        self._features.append(np.asarray(feature, np.float32))
        if len(self._features) < self.window:
            return []
        clusters = temporal_clusters(self._measured(), self.stop)
        return self._take(clusters[:-1] or clusters)

    def flush(self) -> list[tuple[int, int]]:
        """Cluster and commit every frame still held."""
        if not self._features:
            return []
        return self._take(temporal_clusters(self._measured(), self.stop))
