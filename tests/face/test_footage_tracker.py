"""The tracker on the real clips (skipped without ../shared/data)."""

import numpy as np
import pytest

from conftest import footage
from streamreen.testing import run_node
from streamreen_face.layout import expression_measures, jitter
from streamreen_face.tracker_node import Tracker




@pytest.mark.parametrize("name", ["d0.mp4", "d3.mp4"])
def test_correction_cuts_jitter_and_keeps_the_mouth(name):
    from streamreen.testing import run_graph

    frames = run_graph(f"decoder location={footage(name)} ! listsink", {})["out"]
    out = run_node(Tracker, frames)
    assert all(f.meta["face"] for f in out)
    raw = np.array([f.meta["landmarks_raw"] for f in out])
    cor = np.array([f.meta["landmarks"] for f in out])
    assert jitter(cor) <= 0.7 * jitter(raw)
    corr = np.corrcoef(expression_measures(raw)["mouth_open"], expression_measures(cor)["mouth_open"])[0, 1]
    assert corr >= 0.95
