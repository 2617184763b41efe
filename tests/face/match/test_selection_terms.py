"""Frame selection's terms written out: each term min-max normalized over the candidates,
weighed by tau and kappa, the motion term only with a previous selection, the running
expression statistics pooled with their prior, and d_mot's three parts."""

import numpy as np
import pytest

from streamreen_face.layout import expression_measures
from streamreen_face.match.selection import (MEASURES, MOTION_FLOOR, RunningStats, expression_distance,
                                             expression_vectors, motion_distance, select_frame)


def normalized(x):
    x = np.asarray(x, np.float64)
    return (x - x.min()) / (x.max() - x.min())


def scene(seed=0, m=6):
    rng = np.random.default_rng(seed)
    app = rng.uniform(0.2, 0.6, (3, m))  # 3 cluster frames against m candidates
    positions = rng.normal(0, 0.05, (m, 68, 2))
    v_target = rng.normal(0, 0.05, (68, 2))
    expression = rng.uniform(0, 3, m)
    return app, v_target, positions, expression


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("tau, kappa", [(0.8, 0.0), (0.8, 0.5), (2.0, 1.5)])
def test_the_total_is_the_weighted_sum_of_the_normalized_terms(seed, tau, kappa):
    app, v_target, positions, expression = scene(seed)
    previous = 2
    motion = motion_distance(v_target, positions - positions[previous])
    total = normalized(app.mean(0)) + tau * normalized(motion) + kappa * normalized(expression)
    best = int(np.argmin(total))
    chosen = select_frame(app, v_target, positions, previous, tau=tau, expression=expression, kappa=kappa)
    assert (chosen.source, chosen.appearance, chosen.motion, chosen.expression) == pytest.approx(
        (best, app.mean(0)[best], motion[best], expression[best]))
    assert chosen.total == pytest.approx(total[best])


def test_the_first_cluster_is_chosen_by_appearance_alone():
    app, v_target, positions, expression = scene(1)
    for v, previous in ((None, 2), (v_target, None)):
        chosen = select_frame(app, v, positions, previous, expression=expression)
        assert chosen.source == int(np.argmin(app.mean(0))) and chosen.motion is None
        assert chosen.total == pytest.approx(normalized(app.mean(0))[chosen.source])


def test_defaults_are_the_papers_tau_and_no_expression_term():
    app, v_target, positions, expression = scene(2)
    motion = motion_distance(v_target, positions - positions[0])
    total = normalized(app.mean(0)) + 0.8 * normalized(motion)
    chosen = select_frame(app, v_target, positions, 0, expression=expression, gaze=expression)
    assert chosen.source == int(np.argmin(total)) and chosen.total == pytest.approx(total.min())  # no gaze term either


@pytest.mark.parametrize("seed", range(3))
def test_the_gaze_term_is_weighed_like_the_others_and_off_at_zero(seed):
    app, v_target, positions, expression = scene(seed)
    gaze = np.random.default_rng(seed + 10).uniform(0, 2, len(expression))
    for weight in (0.0, 0.6, 2.5):
        motion = motion_distance(v_target, positions - positions[1])
        total = normalized(app.mean(0)) + 0.8 * normalized(motion) + weight * normalized(gaze)
        chosen = select_frame(app, v_target, positions, 1, gaze=gaze, gaze_weight=weight)
        assert chosen.source == int(np.argmin(total)) and chosen.total == pytest.approx(total.min())
        assert chosen.gaze == pytest.approx(gaze[chosen.source])
    assert select_frame(app, v_target, positions, 1).gaze is None


def test_a_gaze_term_can_decide_the_choice():
    app = np.array([[0.0, 0.5, 1.0]])  # appearance alone picks 0
    gaze = np.array([1.0, 0.0, 0.5])  # the gaze picks 1
    positions = np.zeros((3, 68, 2))
    assert select_frame(app, None, positions, None, gaze=gaze, gaze_weight=0.6).source == 1  # totals 0.6, 0.5, 1.25
    assert select_frame(app, None, positions, None, gaze=gaze, gaze_weight=0.4).source == 0  # totals 0.4, 0.5, 1.2
    assert select_frame(app, None, positions, None, gaze=gaze).source == 0  # off by default


def test_equal_candidates_normalize_to_zero():
    app = np.full((2, 4), 0.3)
    chosen = select_frame(app, None, np.zeros((4, 68, 2)), None)
    assert (chosen.source, chosen.total) == (0, 0.0)


def test_motion_distance_parts():
    rng = np.random.default_rng(5)
    vt = rng.normal(0, 0.1, (68, 2))
    vs = rng.normal(0, 0.1, (3, 68, 2))
    vs[0, :5] = 0.001  # still landmarks: no angle
    d1 = np.linalg.norm(vt[None] - vs, axis=-1).mean(-1)
    nt, ns = np.linalg.norm(vt, axis=-1), np.linalg.norm(vs, axis=-1)
    moving = (nt[None] > MOTION_FLOOR) & (ns > MOTION_FLOOR)
    cos = (vt[None] * vs).sum(-1) / (nt[None] * ns)
    d2 = np.where(moving, 1 - cos, 0.0).mean(-1)
    d3 = np.abs(nt[None] - ns).mean(-1)
    assert motion_distance(vt, vs) == pytest.approx(1 - (np.exp(-d1) + np.exp(-d2) + np.exp(-d3)) / 3)
    # perpendicular motions exactly at the floor are still: no angle (d2 = 0, not 1)
    across = np.zeros((1, 68, 2))
    across[0, :, 1] = MOTION_FLOOR
    along = np.zeros((68, 2))
    along[:, 0] = MOTION_FLOOR
    for vt, vs in ((along, across * 2), (across[0] * 2, along[None])):  # one at the floor, then the other
        d1 = np.linalg.norm(vt[None] - vs, axis=-1).mean()
        d3 = np.abs(np.linalg.norm(vt, axis=-1)[None] - np.linalg.norm(vs, axis=-1)).mean()
        assert motion_distance(vt, vs) == pytest.approx(1 - (np.exp(-d1) + 1 + np.exp(-d3)) / 3)


def test_expression_vectors_and_distance():
    rng = np.random.default_rng(6)
    points = rng.uniform(50, 150, (4, 68, 2))
    vectors = expression_vectors(points)
    measures = expression_measures(points)
    assert vectors.shape == (4, 5) and np.allclose(vectors, np.stack([measures[k] for k in MEASURES], -1))
    assert expression_distance(vectors[0], vectors) == pytest.approx(np.linalg.norm(vectors - vectors[0], axis=1))


def test_running_stats_pool_the_prior_with_every_batch():
    stats = RunningStats(np.zeros(5), np.full(5, 0.5), prior_frames=10)
    rng = np.random.default_rng(7)
    a, b = rng.normal(1, 0.3, (4, 5)), rng.normal(1, 0.3, (6, 5))
    stats.add(a)
    stats.add(b)
    data = np.vstack([a, b])
    assert stats.mean == pytest.approx(data.sum(0) / 20)
    own = ((data - data.mean(0)) ** 2).sum(0)
    assert stats.spread == pytest.approx(np.sqrt((10 * 0.25 + own) / 20))
