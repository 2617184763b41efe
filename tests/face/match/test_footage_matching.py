"""Matching across two people on the real clips (skipped without ../shared/data)."""

import numpy as np

from conftest import footage
from streamreen.testing import run_graph
from streamreen_face.srcdb.build import open_database
from streamreen_face.match.selection import expression_vectors


def selection_following(source, target, kappa: float) -> float:
    """Mean over the five expression measures of the correlation, over the target's
    clusters, between the cluster's mean measure and its selected source frame's (one frame
    for the whole face, the paper's selection)."""
    out = run_graph(f"decoder location={target} max_frames=200 ! tracker ! features source={source} ! clusterer "
                    f"! matcher source={source} kappa={kappa} regions=whole gaze=0 ! listsink")["out"]
    db = open_database("", str(source))
    clusters: dict[int, list] = {}
    for f in out:
        if f.meta.get("selection") is not None:
            clusters.setdefault(f.meta["selection"]["cluster"], []).append(f)
    target_expr = np.array([expression_vectors(np.array([f.meta["landmarks"] for f in c])).mean(0) for c in clusters.values()])
    chosen = [db.position_of(c[0].meta["source_frame"]) for c in clusters.values()]
    source_expr = expression_vectors(db.landmarks[chosen])
    return float(np.mean([np.corrcoef(target_expr[:, k], source_expr[:, k])[0, 1] for k in range(target_expr.shape[1])]))


def test_expression_term_makes_selections_follow_another_persons_expression(tmp_path, monkeypatch):
    monkeypatch.setenv("STREAMREEN_CACHE", str(tmp_path))
    source, target = footage("d3.mp4"), footage("d10.mp4")
    paper, ours = selection_following(source, target, 0.0), selection_following(source, target, 1.0)
    assert ours > paper + 0.15 and ours > 0.5


def test_self_reenactment_survives_frames_dropped_before_tracking(tmp_path, monkeypatch):
    """What a live run on a slow machine does to s18.mp4 (720p, a still face): a fifth of
    the frames never reach the tracker. The selections must still stay in their clusters.

    One draw of the dropped frames is too few clusters (43-71) to judge: measured
    2026-12-17 over the three draws here, 3/60, 6/64 and 10/43 mismatched before the flow's
    crops were shrunk in two steps, 7/71, 3/67 and 2/52 after. So the three are counted
    together, against 12% (a selection that ignored its cluster would miss most)."""
    monkeypatch.setenv("STREAMREEN_CACHE", str(tmp_path))
    clip = footage("s18.mp4")
    decoded = run_graph(f"decoder location={clip} ! listsink")["out"]
    missed = total = 0
    for seed in (0, 1, 2):
        rng = np.random.default_rng(seed)
        frames = [f for f in decoded if rng.random() >= 0.2]
        out = run_graph(f"listsrc ! tracker mode=causal ! features source={clip} ! clusterer window=10 ! matcher source={clip} ! listsink",
                        {"src": frames})["out"]
        clusters = {f.meta["selection"]["cluster"]: f.meta["selection"] for f in out if f.meta.get("selection")}
        missed += sum(not c["start"] <= c["source_frame"] <= c["end"] for c in clusters.values())
        total += len(clusters)
    assert total > 90 and missed / total <= 0.12, f"{missed} of {total} clusters mismatched"
