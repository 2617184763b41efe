"""The face split into eyes and mouth for region-wise selection, the gaze term, and the
matcher's split on a synthetic clip whose mouth opens while its eyes stay still."""

import json

import cv2
import numpy as np
import pytest

from streamreen import Frame
from streamreen.testing import run_node
from streamreen_face.layout import LEFT_BROW, LEFT_EYE, MOUTH, RIGHT_BROW, RIGHT_EYE
from streamreen_face.match.distance import appearance_distance, bin_weights
from streamreen_face.match.gaze import gaze_distance, iris_positions
from streamreen_face.match.nodes import Matcher
from streamreen_face.match.regions import PARTS, RegionDistances, descriptor_slices
from streamreen_face.match.selection import MEASURES
from streamreen_face.srcdb.database import FORMAT, VERSION, SourceDatabase
from streamreen_face.srcdb.features import BINS, REGIONS, FeatureExtractor

from ..synthetic import portrait, portrait_landmarks


def test_each_part_has_its_own_tiles_landmarks_and_measures():
    eyes, mouth = PARTS["eyes"], PARTS["mouth"]
    assert eyes.tiles == pytest.approx({"right_eye": 0.375, "left_eye": 0.375, "nose": 0.25})
    assert mouth.tiles == pytest.approx({"mouth": 6 / 7, "nose": 1 / 7})
    assert set(eyes.landmarks) == set(np.concatenate([RIGHT_BROW, LEFT_BROW, RIGHT_EYE, LEFT_EYE]))
    assert set(mouth.landmarks) == set(MOUTH) | set(range(4, 13))
    assert not set(eyes.landmarks) & set(mouth.landmarks)
    assert [MEASURES[i] for i in eyes.measures] == ["eye_open_right", "eye_open_left", "brow_height"]
    assert [MEASURES[i] for i in mouth.measures] == ["mouth_open", "mouth_width"]
    slices = descriptor_slices()
    assert list(slices) == [name for name, *_ in REGIONS]
    assert slices["mouth"] == slice(0, 15 * BINS) and slices["nose"].stop == 35 * BINS


def test_region_distances_are_the_weighted_tile_distances():
    rng = np.random.default_rng(0)
    descriptors = rng.random((7, 35 * BINS)).astype(np.float32)  # the identities hold for any non-negative bins
    slices = descriptor_slices()
    distances = RegionDistances(descriptors[2:]).query(descriptors[:2])

    def only(names_weights):
        weights = np.zeros(descriptors.shape[1], np.float32)
        for name, _, (rows, cols), _ in REGIONS:
            weights[slices[name]] = 0.25 * names_weights.get(name, 0.0) / (rows * cols)
        return appearance_distance(descriptors[:2], descriptors[2:], weights)

    for part in PARTS.values():
        assert distances[part.name] == pytest.approx(only(part.tiles), abs=1e-5)
    # the paper's d_app is the same tiles at the paper's weights
    whole = only({name: w for name, _, _, w in REGIONS})
    assert whole == pytest.approx(appearance_distance(descriptors[:2], descriptors[2:], bin_weights()), abs=1e-5)


def _eye_with_iris(dx: float) -> tuple[np.ndarray, np.ndarray]:
    """A grey face with both eyes as light almonds and a dark iris moved ``dx`` eye widths
    sideways: (image (H, W) uint8, landmarks (68, 2))."""
    lm = portrait_landmarks().astype(np.float64)
    gray = np.full(portrait().shape[:2], 120, np.uint8)
    for eye in (RIGHT_EYE, LEFT_EYE):
        pts = lm[eye]
        cv2.fillConvexPoly(gray, np.round(pts).astype(np.int32), 230)
        width = np.linalg.norm(pts[3] - pts[0])
        centre = (pts[0] + pts[3]) / 2 + (dx * width, 0)
        cv2.circle(gray, tuple(int(v) for v in np.round(centre)), max(2, int(width / 6)), 20, -1)
    return gray, lm


def test_iris_position_follows_the_dark_pixels():
    left, lm = _eye_with_iris(-0.2)
    middle, _ = _eye_with_iris(0.0)
    right, _ = _eye_with_iris(0.2)
    xs = [iris_positions(g, lm)[[0, 2]] for g in (left, middle, right)]
    assert np.all(xs[0] < xs[1] - 0.04) and np.all(xs[2] > xs[1] + 0.04)  # the polygon clips the moved iris
    assert np.all(np.abs(xs[1]) < 0.05)
    positions = np.array([iris_positions(g, lm) for g in (left, middle, right)])
    assert np.argmin(gaze_distance(iris_positions(right, lm), positions)) == 2
    shut = lm.copy()
    for a, b in ((36, 39), (42, 45)):  # the lids on the line between the corners
        shut[[a + 1, a + 5]] = (2 * shut[a] + shut[b]) / 3
        shut[[a + 2, a + 4]] = (shut[a] + 2 * shut[b]) / 3
    assert np.isnan(iris_positions(middle, shut)).all()
    assert gaze_distance(np.full(4, np.nan), positions) == pytest.approx(np.zeros(3))


# --- the matcher's split on a synthetic clip ---------------------------------------------

def _face(mouth_open: bool, squint: bool, jitter: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The portrait with an open (dark, striped) or closed mouth and open or squinting
    (painted, narrowed) eyes, shifted by up to 0.15 px: (image, landmarks (68, 2))."""
    image = portrait().copy()
    lm = portrait_landmarks().astype(np.float32).copy()
    ys, xs = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
    if mouth_open:
        mask = np.zeros(image.shape[:2], np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(lm[48:60].astype(np.int32)), 1)
        image[mask > 0] = (((ys // 3) % 2) * 160 + 30)[mask > 0, None].astype(np.uint8)
        lm[61:64, 1] -= 4
        lm[65:68, 1] += 4
    if squint:
        mask = np.zeros(image.shape[:2], np.uint8)
        for eye in (RIGHT_EYE, LEFT_EYE):
            cv2.fillConvexPoly(mask, cv2.convexHull(lm[eye].astype(np.int32)), 1)
        around = cv2.dilate(mask, np.ones((5, 5), np.uint8)) > 0
        image[around] = (((xs // 2) % 2) * 150 + 50)[around, None].astype(np.uint8)
        lm[[37, 38, 43, 44], 1] += 2
        lm[[40, 41, 46, 47], 1] -= 2
    if jitter:
        rng = np.random.default_rng(jitter)
        m = np.float32([[1, 0, rng.uniform(-0.15, 0.15)], [0, 1, rng.uniform(-0.15, 0.15)]])
        image = cv2.warpAffine(image, m, (image.shape[1], image.shape[0]), borderMode=cv2.BORDER_REFLECT)
    return image, lm


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    """Three source frames: A eyes open, mouth closed; B squinting, mouth open; C
    squinting, mouth closed. Only A has the target's eyes, only B its open mouth."""
    faces = [_face(False, False), _face(True, True), _face(False, True)]
    reference = faces[0][1]
    ex = FeatureExtractor(reference)
    described = [ex.describe(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), lm) for im, lm in faces]
    jpegs = [cv2.imencode(".jpg", cv2.cvtColor(im, cv2.COLOR_RGB2BGR))[1].ravel() for im, _ in faces]
    landmarks = np.array([lm for _, lm in faces], np.float32)
    aligned = np.array([a for _, a in described], np.float32)
    affines = np.array([ex.alignment(lm) for lm in landmarks], np.float32)
    h, w = faces[0][0].shape[:2]
    header = {"format": FORMAT, "version": VERSION, "key": "synthetic", "source": None, "params": {}, "size": [w, h],
              "rate": [30, 1], "reference_frame": 0}
    db = SourceDatabase(header, np.arange(3), landmarks, affines, aligned, landmarks.copy(), aligned.copy(),
                        np.array([d for d, _ in described], np.float32), reference, np.concatenate(jpegs),
                        np.concatenate([[0], np.cumsum([len(j) for j in jpegs])]).astype(np.int64))
    path = tmp_path_factory.mktemp("regions") / "abc.srcdb"
    db.save(path)
    return path, ex


def _target_frames(ex: FeatureExtractor) -> list[Frame]:
    """12 frames in 4 clusters of 3: eyes open throughout, the mouth closed then open."""
    frames = []
    for i in range(12):
        image, lm = _face(i >= 6, False, jitter=i + 1)
        descriptor, aligned = ex.describe(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), lm)
        start = 3 * (i // 3)
        frames.append(Frame(image, i, i, meta={"face": True, "landmarks": lm, "lbp": descriptor, "aligned_landmarks": aligned,
                                              "cluster": i // 3, "cluster_start": start, "cluster_end": start + 2,
                                              "cluster_center": start + 1}))
    return frames


def test_the_mouths_selection_follows_and_the_eyes_stays(database, tmp_path):
    path, ex = database
    report = tmp_path / "split.json"
    out = run_node(Matcher, _target_frames(ex), {"db": str(path), "regions": "split", "report": str(report)})
    clusters = json.loads(report.read_text())["clusters"]
    assert len(out) == 12 and len(clusters) == 4
    assert [c["source_frame"] for c in clusters] == [0, 0, 0, 0]  # the eyes: A, never changed
    mouths = [c["mouth"]["source_frame"] for c in clusters]
    assert mouths[0] in (0, 2) and mouths[1] in (0, 2) and mouths[2:] == [1, 1]  # closed, then B's open mouth
    assert [f.meta["source_frame"] for f in out] == [0] * 12
    assert [f.meta["selection"]["mouth"]["source_frame"] for f in out][6:] == [1] * 6
    whole = run_node(Matcher, _target_frames(ex), {"db": str(path), "regions": "whole"})
    assert "mouth" not in whole[0].meta["selection"]


def test_the_clusters_are_kept_for_a_report_only(database):
    """A live run of hours must not grow with the record a report would need."""
    from streamreen.testing import make_node

    path, ex = database
    quiet = make_node(Matcher, {"db": str(path)})
    run_node(quiet, _target_frames(ex))
    assert quiet.clusters == []
    asked = make_node(Matcher, {"db": str(path)})
    asked.reporting = True  # streamreen run --report
    run_node(asked, _target_frames(ex))
    assert [c["start"] for c in asked.report()["clusters"]] == [0, 3, 6, 9]
