"""The temporal clustering against a direct implementation of its documented rule, on
distance matrices whose blocks are far from uniform (so the linkage decides the order)."""

import numpy as np
import pytest

from streamreen_face.match.clustering import Distances, WindowClusterer, temporal_clusters


def documented_rule(d: np.ndarray, stop: str) -> list[tuple[int, int]]:
    """Clusters as the module doc words it, written for clarity: the consecutive pair with
    the smallest mean distance over all pairs across it is merged if both are single frames
    or the merged variance (over all ordered pairs, diagonal included) is below the larger
    of the two; a failing pair is set aside until one of its clusters changes
    ("exhausted"), or ends the clustering ("first-failure")."""
    clusters = [[i] for i in range(len(d))]
    set_aside = set()

    def variance(c):
        return d[np.ix_(c, c)].var() if len(c) > 1 else 0.0

    while len(clusters) > 1:
        pairs = [(d[np.ix_(a, b)].mean(), i) for i, (a, b) in enumerate(zip(clusters, clusters[1:]))
                 if (a[0], b[0], b[-1]) not in set_aside]
        if not pairs:
            break
        _, i = min(pairs)
        a, b = clusters[i], clusters[i + 1]
        if (len(a) == 1 and len(b) == 1) or variance(a + b) < max(variance(a), variance(b)):
            clusters[i : i + 2] = [a + b]
        elif stop == "first-failure":
            break
        else:
            set_aside.add((a[0], b[0], b[-1]))
    return [(c[0], c[-1]) for c in clusters]


def expression_features(seed: int, frames: int) -> np.ndarray:
    """(T,) 1-D "expressions": a few levels held for uneven stretches, with noise of uneven
    size, so that mean, max and min linkage order the merges differently."""
    rng = np.random.default_rng(seed)
    levels = np.repeat(rng.uniform(0, 10, frames), rng.integers(2, 9, frames))[:frames]
    return levels + rng.normal(0, 1, frames) * rng.uniform(0.1, 1.5, frames)


def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a[:, None, 0] - b[None, :, 0])


@pytest.mark.parametrize("stop", ["exhausted", "first-failure"])
@pytest.mark.parametrize("seed", range(6))
def test_clusters_follow_the_documented_average_linkage_rule(seed, stop):
    x = expression_features(seed, 40)
    d = np.abs(x[:, None] - x[None, :])
    expected = documented_rule(d, stop)
    assert temporal_clusters(d, stop) == expected
    assert len(expected) < len(d)  # something merged: the test looks at merges


def test_the_lazy_distances_of_a_long_sequence_follow_the_same_rule():
    x = expression_features(7, 90)  # past DENSE_UP_TO: read block by block
    lazy = Distances(distance)
    for v in x:
        lazy.append(np.array([v]))
    assert temporal_clusters(lazy) == documented_rule(np.abs(x[:, None] - x[None, :]), "exhausted")


@pytest.mark.parametrize("stop", ["exhausted", "first-failure"])
def test_short_sequences_follow_the_rule_at_both_ends(stop):
    # few frames: most merges are at the first or the last pair, where one neighbour's
    # linkage must be updated and the other does not exist
    checked = 0
    for seed in range(60):
        x = expression_features(100 + seed, 3 + seed % 8)
        d = np.abs(x[:, None] - x[None, :])
        assert temporal_clusters(d, stop) == documented_rule(d, stop), seed
        checked += len(documented_rule(d, stop)) < len(d)
    assert checked > 30


def test_one_frame_is_one_cluster_and_none_is_none():
    assert temporal_clusters(np.zeros((1, 1))) == [(0, 0)]
    assert temporal_clusters(np.zeros((0, 0))) == []


def test_an_unknown_stop_rule_is_refused():
    with pytest.raises(ValueError, match="^stop must be one of exhausted, first-failure, found 'never'$"):
        temporal_clusters(np.zeros((2, 2)), "never")


def pushed(x: np.ndarray, window: int, stop: str = "exhausted") -> tuple[list[list[tuple[int, int]]], list[tuple[int, int]]]:
    """What each push of ``x`` committed, and what the flush committed."""
    clusterer = WindowClusterer(window, distance, stop)
    return [clusterer.push(np.array([v])) for v in x], clusterer.flush()


def test_a_window_of_one_commits_every_frame_as_it_comes():
    commits, rest = pushed(np.array([0.0, 0.0, 5.0]), 1)
    assert commits == [[(0, 0)], [(1, 1)], [(2, 2)]] and rest == []
    with pytest.raises(ValueError, match="^window must be at least 1, found 0$"):
        WindowClusterer(0, distance)


@pytest.mark.parametrize("stop", ["exhausted", "first-failure"])
def test_the_window_clusterer_passes_its_stop_rule_on(stop):
    x = expression_features(3, 30)
    d = np.abs(x[:, None] - x[None, :])
    commits, rest = pushed(x, 30, stop)
    assert commits[:-1] == [[]] * 29  # nothing is committed before the window is full
    assert commits[-1] + rest == temporal_clusters(d, stop) == documented_rule(d, stop)
    assert rest == [temporal_clusters(d, stop)[-1]]  # the last cluster may still grow: the flush commits it
    commits, rest = pushed(x, 50, stop)  # the window never fills: the flush clusters everything
    assert commits == [[]] * 30 and rest == temporal_clusters(d, stop)
    assert temporal_clusters(d, "exhausted") != temporal_clusters(d, "first-failure")  # so the rule shows


def test_a_full_window_commits_all_but_its_last_cluster_and_one_cluster_filling_it_whole():
    commits, rest = pushed(np.array([0.0, 0.1, 0.0, 9.0, 9.1, 9.0, 9.1]), 4)
    assert commits[3] == [(0, 2)]  # clusters (0, 2) and (3, 3): the last may grow
    flat = [c for batch in commits for c in batch] + rest
    assert flat[0] == (0, 2) and flat[-1][1] == 6 and all(b[0] == a[1] + 1 for a, b in zip(flat, flat[1:]))
    commits, rest = pushed(np.array([0.0, 3.0, 1.0, 7.0, 2.0]), 2)  # two single frames always merge
    assert commits == [[], [(0, 1)], [], [(2, 3)], []] and rest == [(4, 4)]  # one cluster fills the window


def test_the_window_spans_frame_positions_so_skipped_frames_do_not_lengthen_the_wait():
    x = expression_features(5, 40)
    positions = list(range(0, 120, 3))  # every third frame arrives
    clusterer = WindowClusterer(6, distance)
    waits = {}  # push number: positions it waited
    for k, position in enumerate(positions):
        for start, end in clusterer.push(np.array([x[k]]), position):
            waits.update({i: position - positions[i] for i in range(start, end + 1)})
    for start, end in clusterer.flush():
        waits.update({i: None for i in range(start, end + 1)})
    assert sorted(waits) == list(range(40))  # every frame committed once
    # at most window - 1 positions, as with every frame there, and up to the next frame that arrives (2 more here)
    assert max(w for w in waits.values() if w is not None) <= 5 + 2
    counted = WindowClusterer(6, distance)  # counted in pushes, the same frames would wait up to 15 positions
    assert [counted.push(np.array([v])) for v in x[:5]] == [[]] * 5
    fresh = WindowClusterer(6, distance)
    assert fresh.push(np.array([x[0]]), 200) == [] and fresh.push(np.array([x[1]]), 206) != []  # 200 .. 206 spans the window
