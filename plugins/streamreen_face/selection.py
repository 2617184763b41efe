"""Frame selection (paper 5.2): the source frame that best matches a target cluster.

d(C, s) = sum over t in C of d_app(t, s) + tau * d_mot(v_C, v_s), with v_C the difference of
the average aligned landmark positions in C^k and C^(k-1), and v_s the difference of the
aligned landmarks of candidate s and the previously selected source frame. Landmark
positions are aligned to the reference and divided by its inter-ocular distance.

d_mot = 1 - (1/3) (exp(-d1) + exp(-d2) + exp(-d3)) with d1 the mean Euclidean distance
of the motion vectors, d2 the mean angular distance 1 - cos, d3 the mean difference of
their lengths.

Choices (the paper is silent or informal):
* "normalized to [0, 1]": the aggregated appearance term is the mean of d_app over the
  cluster (d_app lies in [0, 1]); then both terms are min-max normalized over the
  candidates, so tau = 0.8 weighs their spread across candidates, not their raw scales;
* the first cluster has no previous cluster and no previous selection: appearance only;
* a zero motion vector: 1 - cos is 0 when both vectors are zero, 1 when only one is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ZERO = 1e-6


def motion_distance(v_target: np.ndarray, v_source: np.ndarray) -> np.ndarray:
    """d_mot between one (68, 2) target motion and (M, 68, 2) candidate motions: (M,)."""
    vt = np.asarray(v_target, np.float64)[None]
    vs = np.asarray(v_source, np.float64)
    d1 = np.linalg.norm(vt - vs, axis=-1).mean(-1)
    nt = np.linalg.norm(vt, axis=-1)
    ns = np.linalg.norm(vs, axis=-1)
    both = (nt > ZERO) & (ns > ZERO)
    cos = np.where(both, (vt * vs).sum(-1) / np.where(both, nt * ns, 1.0), 0.0)
    one_zero = (nt > ZERO) != (ns > ZERO)
    angular = np.where(both, 1.0 - cos, np.where(one_zero, 1.0, 0.0))
    d2 = angular.mean(-1)
    d3 = np.abs(nt - ns).mean(-1)
    return 1.0 - (np.exp(-d1) + np.exp(-d2) + np.exp(-d3)) / 3.0


def _minmax(x: np.ndarray) -> np.ndarray:
    span = float(x.max() - x.min())
    return (x - x.min()) / span if span > 0 else np.zeros_like(x)


@dataclass(frozen=True)
class Selection:
    """The chosen source frame (index into the database) with its distances: the mean
    appearance distance, the motion distance (None for the first cluster) and the total of
    the normalized terms."""

    source: int
    appearance: float
    motion: float | None
    total: float


def select_frame(app_rows: np.ndarray, v_target: np.ndarray | None, source_positions: np.ndarray,
                 previous: int | None, tau: float = 0.8) -> Selection:
    """Pick the source frame for one cluster.

    app_rows : (k, M) d_app of the cluster's k frames against the M source frames.
    v_target : (68, 2) motion from the previous cluster, or None for the first cluster.
    source_positions : (M, 68, 2) normalized aligned source landmarks.
    previous : index of the previously selected source frame, or None.
    """
    appearance = np.asarray(app_rows, np.float64).mean(0)
    total = _minmax(appearance)
    motion = None
    if v_target is not None and previous is not None:
        motion = motion_distance(v_target, source_positions - source_positions[previous])
        total = total + tau * _minmax(motion)
    best = int(np.argmin(total))
    return Selection(best, float(appearance[best]), None if motion is None else float(motion[best]), float(total[best]))
