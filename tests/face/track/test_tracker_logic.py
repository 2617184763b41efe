"""The tracker's decisions on a scripted world (tests/face/track/fakes.py): when it detects,
which face it follows, when it keeps or gives up a face, scene cuts, the person to follow,
and the detection budget; and the small functions it is built from."""

from __future__ import annotations

import numpy as np
import pytest

from streamreen_face.layout import box_of, iou
from streamreen_face.track.detection import Detection
from streamreen_face.track.tracking import (VOUCH_SCORE, Budget, FaceTracker, Observation, TrackingParams, fit_confidence,
                                            mean_change, repeats, scene_cut, shrink, thumbnail)

from .fakes import Backend, Detector, Embedder, Face, World, face_shape, frame


def tracker(world: World, picture: np.ndarray | None = None, **params: object) -> FaceTracker:
    """A tracker of the world's faces; ``picture``: the embedding of the person to follow."""
    embedder = Embedder(world) if picture is not None else None
    return FaceTracker(Backend(world), Detector(world), TrackingParams(**params), person=picture, embedder=embedder)


def run(t: FaceTracker, world: World, script: list[list[Face]], level: int = 100) -> list[Observation]:
    out = []
    for i, faces in enumerate(script):
        world.faces = faces
        out.append(t.update(*frame(level), index=i))
    return out


def confidence_of(face: Face) -> float:
    """The fit confidence of ``face`` fitted from its detector box: the second box's centre
    is 5 % of the width to the right, so the fits differ by wobble x 0.05 x width."""
    box = face.detector_box()
    d = face.wobble * 0.05 * float(box[2] - box[0]) / 40.0  # the shape's inter-ocular distance is 40
    return float(np.exp(-((d / 0.05) ** 2)))


# the small functions

def test_mean_change_is_the_mean_absolute_difference_in_grey_levels() -> None:
    a = np.zeros((4, 8), np.uint8)
    b = a.copy()
    b[:, :4] = 3  # half the pixels 3 levels brighter
    assert mean_change(a, b) == 1.5 and mean_change(b, a) == 1.5 and mean_change(a, a) == 0.0
    c = np.full((4, 8), 200, np.uint8)
    assert mean_change(a, c) == 200.0  # no wrap-around in uint8


def test_a_scene_cut_is_a_mean_change_above_the_threshold() -> None:
    a = np.zeros((32, 32), np.uint8)
    assert not scene_cut(None, a, 30.0)
    assert not scene_cut(a, np.full((32, 32), 30, np.uint8), 30.0)  # exactly the threshold: not above
    assert scene_cut(a, np.full((32, 32), 31, np.uint8), 30.0)


def test_shrink_averages_4_by_4_blocks_and_the_thumbnail_averages_too() -> None:
    """Area averaging: one bright pixel in a corner of a block counts for 1/16 of it (a
    sampling resize would miss it)."""
    gray = np.zeros((16, 24), np.uint8)
    gray[0, 0] = 160
    gray[4:8, 4:8] = 96
    small = shrink(gray)
    assert small.shape == (4, 6) and small.dtype == np.uint8
    assert small[0, 0] == 10 and small[1, 1] == 96 and small[0, 1] == 0
    small = np.zeros((96, 96), np.uint8)
    small[::3, ::3] = 180  # a bright pixel at the corner of every 3 x 3 block
    thumb = thumbnail(small)
    assert thumb.shape == (32, 32) and thumb.dtype == np.uint8 and (thumb == 20).all()
    big = np.random.default_rng(0).integers(0, 256, (720, 1280)).astype(np.uint8)
    assert abs(float(thumbnail(shrink(big)).mean()) - float(big.mean())) < 1.0


def test_repeats_need_a_small_mean_change_and_no_large_local_one() -> None:
    a = np.full((8, 8), 100, np.uint8)
    b = a.copy()
    b[0, 0] = 108  # mean change 8 / 64 = 0.125
    assert repeats(a, b, 0.125) and repeats(a, b, 0.2)
    assert not repeats(a, b, 0.1)
    assert not repeats(None, b, 0.2) and not repeats(a, b, 0.0) and not repeats(a, b[:4], 0.2)
    assert not repeats(a, a, 0.0)  # a tolerance of 0 is off, even for the same picture
    two = a.copy()
    two[0, 0] = two[5, 5] = 120  # 20 levels at two places: nowhere more than 24
    assert repeats(a, two, 1.0)
    c = a.copy()
    c[0, 0] = 124  # change 24 at one pixel: the local limit, included
    assert repeats(a, c, 0.5) and not repeats(a, c, 0.5, local=23)
    d = a.copy()
    d[0, 0] = 125
    assert not repeats(a, d, 0.5)  # a mean change of 0.39, but 25 levels at one place


def test_the_budget_saves_up_to_four_frames_and_spends() -> None:
    unlimited = Budget(0.0)
    unlimited.spend(5.0)
    assert unlimited.allows() and unlimited.credit == 0.0
    budget = Budget(0.01)
    assert not budget.allows()  # nothing saved yet
    for _ in range(6):
        budget.tick()
    assert budget.credit == pytest.approx(0.04) and budget.allows()
    budget.spend(0.03)
    assert budget.credit == pytest.approx(0.01) and budget.allows()
    budget.spend(0.01)
    assert budget.credit == pytest.approx(0.0, abs=1e-12)
    budget.spend(0.02)
    assert not budget.allows()
    budget.tick()
    assert budget.credit == pytest.approx(-0.01) and not budget.allows()


def test_the_fit_confidence_of_a_tiny_face_is_still_over_its_inter_ocular_distance() -> None:
    a = face_shape(scale=1 / 80)  # eyes half a pixel apart
    b = a + np.float32(0.01)  # every point 0.0141 px off: 0.028 inter-ocular distances
    d = np.sqrt(2) * 0.01 / 0.5
    assert fit_confidence(a, b) == pytest.approx(np.exp(-((d / 0.05) ** 2)), rel=1e-3)


def test_the_detect_budget_is_given_in_milliseconds() -> None:
    assert tracker(World(), detect_budget=8.0).budget.per_frame == pytest.approx(0.008, rel=1e-12)


def test_an_observation_starts_empty() -> None:
    obs = Observation(found=False)
    assert (obs.landmarks, obs.box, obs.confidence, obs.detected, obs.new_track, obs.face_id, obs.faces, obs.cut,
            obs.shot) == (None, None, 0.0, False, False, None, [], False, 0)


# following one face

def test_the_first_face_is_detected_fitted_and_followed_between_detections() -> None:
    world = World()
    face = Face(face_shape())
    t = tracker(world, redetect_every=3)
    out = run(t, world, [[face]] * 7)
    assert [o.found for o in out] == [True] * 7
    assert [o.detected for o in out] == [True, False, False, True, False, False, True]
    assert [o.new_track for o in out] == [True] + [False] * 6
    first = out[0]
    assert np.array_equal(first.landmarks, face.landmarks) and np.array_equal(first.box, box_of(face.landmarks))
    assert first.confidence == pytest.approx(1.0) and first.face_id == 0
    assert len(first.faces) == 1 and np.array_equal(first.faces[0].box, face.detector_box())
    assert all(o.face_id == 0 for o in out) and all(len(o.faces) == 1 for o in out)
    assert world.detections == 3


def test_the_index_defaults_to_the_frames_seen() -> None:
    world = World([Face(face_shape())])
    t = tracker(world, redetect_every=2)
    assert [t.update(*frame()).detected for _ in range(5)] == [True, False, True, False, True]


def test_the_tracked_fit_starts_from_the_detector_box_carried_with_the_landmarks() -> None:
    """Two fits from the previous frame: the detector's box placed as it was about the
    landmarks, and one 10 % larger with its centre 5 % of its width to the right."""
    world = World()
    t = tracker(world, redetect_every=100)
    faces = [Face(face_shape(100 + 4 * i, 100 + 2 * i)) for i in range(3)]
    run(t, world, [[f] for f in faces])
    assert len(world.fits) == 6  # two fits a frame
    for i in (1, 2):
        a, b = world.fits[2 * i], world.fits[2 * i + 1]
        assert a == pytest.approx(faces[i - 1].detector_box(), abs=1e-3)
        w, h = a[2] - a[0], a[3] - a[1]
        centre = (a[:2] + a[2:]) / 2 + (0.05 * w, 0)
        assert b == pytest.approx(np.concatenate([centre - 0.55 * np.array([w, h]), centre + 0.55 * np.array([w, h])]), abs=1e-3)


def test_a_detector_box_unlike_the_landmark_box_is_carried_with_the_face() -> None:
    """The tracked fit's box keeps the detector box's place and size relative to the
    landmark box, as the face moves and grows."""
    world = World()
    t = tracker(world, redetect_every=100)
    shape, grown = face_shape(), face_shape(150, 120, scale=2.0)
    lb, lb1 = box_of(shape), box_of(grown)
    box = np.array([lb[0] - 10, lb[1] - 30, lb[2] + 6, lb[3] + 2], np.float32)  # room above for the brow
    moved = box.copy()
    moved[:2], moved[2:] = lb1[:2] + (box[:2] - lb[:2]) * 2, lb1[:2] + (box[2:] - lb[:2]) * 2
    run(t, world, [[Face(shape, box=box)], [Face(grown, box=moved)], [Face(grown, box=moved)]])
    assert world.fits[2] == pytest.approx(box, abs=1e-3)  # frame 1, from frame 0's landmarks
    assert world.fits[4] == pytest.approx(moved, abs=1e-3)  # frame 2, from frame 1's: twice the size


def test_an_unconfident_fit_asks_the_detector_and_a_face_found_there_is_kept() -> None:
    world = World()
    t = tracker(world, redetect_every=100, min_confidence=0.3)
    good = Face(face_shape())
    out = run(t, world, [[good], [good]])
    assert [o.detected for o in out] == [True, False]
    wobbly = Face(face_shape(), wobble=1.0, score=0.2)  # fits follow their box: confidence near 0
    world.faces = [wobbly]
    obs = t.update(*frame(), index=2)
    assert obs.detected and obs.found and obs.new_track is False and obs.face_id == 0
    assert obs.confidence < 0.3  # a fresh fit from the detector's box, whatever its confidence
    world.faces = [Face(face_shape(), wobble=0.4)]  # confidence 0.47: the tracked fit is enough
    obs = t.update(*frame(), index=3)
    assert obs.found and not obs.detected and obs.confidence == pytest.approx(confidence_of(world.faces[0]), rel=1e-3)
    assert 0.3 < obs.confidence < 0.6


def test_a_face_neither_fit_nor_detector_finds_is_given_up() -> None:
    world = World()
    t = tracker(world, redetect_every=100)
    out = run(t, world, [[Face(face_shape())], []])
    lost = out[1]
    assert lost.detected and not lost.found and lost.landmarks is None and lost.face_id is None and lost.faces == []
    assert 0 <= lost.confidence < 0.3  # the tracked fit's
    hidden = Face(face_shape(), detectable=False, wobble=1.0)
    t = tracker(world, redetect_every=100)
    out = run(t, world, [[Face(face_shape())], [hidden]])
    assert not out[1].found and out[1].confidence == pytest.approx(confidence_of(hidden), rel=1e-3)


def test_an_undetected_face_is_kept_while_its_fit_is_confident() -> None:
    world = World()
    t = tracker(world, redetect_every=2)
    hidden = Face(face_shape(), detectable=False)
    out = run(t, world, [[Face(face_shape())], [hidden], [hidden], [hidden]])
    assert [o.found for o in out] == [True] * 4
    assert [o.detected for o in out] == [True, False, True, False]  # asked every redetect_every frames, finding nothing
    assert [o.new_track for o in out] == [True, False, False, False] and out[2].new_track is False


def test_a_lost_face_is_looked_for_every_lost_detect_every_frames() -> None:
    world = World()
    t = tracker(world, lost_detect_every=3)
    out = run(t, world, [[]] * 8 + [[Face(face_shape())]] * 2)
    assert [o.detected for o in out] == [True, False, False, True, False, False, True, False, False, True]
    assert [o.found for o in out] == [False] * 9 + [True]
    assert out[9].new_track
    empty = World()
    assert all(o.detected for o in run(tracker(empty), empty, [[]] * 4))  # by default every frame


def test_a_scene_cut_restarts_the_track_and_detects_at_once() -> None:
    world = World()
    t = tracker(world, redetect_every=100, cut_threshold=30.0)
    face = Face(face_shape())
    out = run(t, world, [[face]] * 2)
    world.faces = [face]
    cut = t.update(*frame(level=170), index=2)
    assert cut.cut and cut.shot == 1 and cut.detected and cut.found and cut.new_track
    assert cut.face_id == 1  # identities are forgotten: a new id
    after = t.update(*frame(level=175), index=3)  # 5 levels: the same scene
    assert not after.cut and after.shot == 1 and not after.new_track and not after.detected
    assert not out[1].cut and out[1].shot == 0


def test_a_cut_to_a_picture_without_a_face_loses_it_without_waiting_for_the_slot() -> None:
    world = World()
    t = tracker(world, lost_detect_every=10)
    run(t, world, [[]])  # lost at frame 0: the next attempt would be at frame 10
    world.faces = [Face(face_shape())]
    assert not t.update(*frame(), index=1).detected
    obs = t.update(*frame(level=200), index=2)  # a cut: detect now
    assert obs.cut and obs.detected and obs.found


# which face

def two_faces() -> tuple[Face, Face]:
    """A small face at the left, a large one at the right of a 320 px wide frame."""
    return Face(face_shape(20, 60), score=1.0), Face(face_shape(170, 40, scale=1.5), score=0.8)


@pytest.mark.parametrize("person, chosen", [("largest", 1), ("central", 0)])
def test_a_new_track_follows_the_policys_face_and_reports_both(person: str, chosen: int) -> None:
    world = World()
    faces = (Face(face_shape(124, 96), score=1.0), two_faces()[1])  # a small face at the centre, a large one at the side
    obs = run(tracker(world, person=person), world, [list(faces)])[0]
    assert np.array_equal(obs.landmarks, faces[chosen].landmarks)
    assert len(obs.faces) == 2


def test_the_id_policy_follows_only_that_face() -> None:
    world = World()
    faces = two_faces()
    out = run(tracker(world, person="id", track_id=1), world, [list(faces)] * 2)
    ids = {d.id: d for d in out[0].faces}
    assert sorted(ids) == [0, 1] and out[0].face_id == 1
    assert np.array_equal(out[0].landmarks, faces[1].landmarks)  # detections are numbered best score first
    elsewhere = World()
    nobody = run(tracker(elsewhere, person="id", track_id=5), elsewhere, [list(faces)])[0]
    assert not nobody.found and len(nobody.faces) == 2  # no face 5: none followed, both reported


def test_while_a_face_is_followed_the_detection_over_it_is_taken_not_a_larger_one() -> None:
    world = World()
    small, large = two_faces()
    t = tracker(world, person="largest", redetect_every=2)
    out = run(t, world, [[small], [small, large], [small, large]])
    assert out[2].detected and np.array_equal(out[2].landmarks, small.landmarks) and not out[2].new_track
    assert len(out[2].faces) == 2


def test_a_false_detection_the_landmarks_reject_gives_way_to_the_next() -> None:
    """A larger, better scored box over no face: its fits disagree, the real face's agree."""
    world = World()
    real = Face(face_shape(), score=0.5)
    world.faces = [real]

    class WithFalse(Detector):
        def detect(self, gray: np.ndarray) -> list[Detection]:
            return [Detection(np.array([150, 10, 310, 200], np.float32), 2.0)] + super().detect(gray)

    t = FaceTracker(Backend(world), WithFalse(world), TrackingParams(person="largest"))
    obs = t.update(*frame(), index=0)
    assert obs.found and np.array_equal(obs.landmarks, real.landmarks) and obs.confidence > 0.9
    assert obs.face_id == 1 and len(obs.faces) == 2
    assert world.fits[0] == pytest.approx([150, 10, 310, 200])  # the false one was tried first


@pytest.mark.parametrize("score, found", [(VOUCH_SCORE, True), (VOUCH_SCORE - 0.01, False)])
def test_a_new_face_with_an_unconfident_fit_is_taken_when_the_detector_vouches_for_it(score: float, found: bool) -> None:
    world = World()
    obs = run(tracker(world), world, [[Face(face_shape(), score=score, wobble=1.0)]])[0]
    assert obs.found is found and obs.detected
    if found:
        assert obs.confidence < 0.3 and obs.new_track


def test_the_first_vouched_face_is_taken_when_none_fits() -> None:
    world = World()
    low = Face(face_shape(10, 10), score=0.9, wobble=1.0)
    lower = Face(face_shape(180, 120, scale=1.5), score=0.7, wobble=1.0)
    obs = run(tracker(world, person="largest"), world, [[low, lower]])[0]
    assert obs.found and obs.face_id == 1  # the larger first, in the policy's order
    assert np.allclose(box_of(obs.landmarks)[2:] - box_of(obs.landmarks)[:2], box_of(lower.landmarks)[2:] - box_of(lower.landmarks)[:2])


def test_a_different_face_found_where_the_followed_one_was_lost_is_a_new_track() -> None:
    world = World()
    t = tracker(world, redetect_every=100)
    first = Face(face_shape(20, 60))
    other = Face(face_shape(190, 60))
    out = run(t, world, [[first], [other]])
    assert out[1].found and out[1].new_track and out[1].face_id == 1 and out[1].detected


# the person in a picture

def test_a_person_picture_follows_only_faces_near_it_nearest_first() -> None:
    world = World()
    me = np.array([1, 0, 0, 0], np.float32)
    near = Face(face_shape(20, 60), identity=np.array([1, 0.25, 0, 0], np.float32))
    nearer = Face(face_shape(190, 60), identity=np.array([1, 0.125, 0, 0], np.float32), score=0.5)
    stranger = Face(face_shape(110, 150, scale=0.8), identity=np.array([0, 0, 1, 0], np.float32), score=2.0)
    t = tracker(world, picture=me, person_tolerance=0.5, redetect_every=1)
    out = run(t, world, [[near, nearer, stranger]] * 3)
    assert all(o.found for o in out) and np.array_equal(out[0].landmarks, nearer.landmarks)
    assert len(world.embedded) == 3  # each face judged once a shot
    w2 = World()
    alone = tracker(w2, picture=me, person_tolerance=0.5)
    assert not run(alone, w2, [[stranger]])[0].found
    edge = World()
    at = tracker(edge, picture=me, person_tolerance=0.25)
    assert run(at, edge, [[near]])[0].found  # at the tolerance: the person


def test_a_person_is_judged_again_after_a_scene_cut() -> None:
    world = World()
    me = np.array([1, 0, 0, 0], np.float32)
    face = Face(face_shape(), identity=me)
    t = tracker(world, picture=me, redetect_every=1)
    run(t, world, [[face]] * 3)
    assert len(world.embedded) == 1
    world.faces = [face]
    assert t.update(*frame(level=220), index=3).found
    assert len(world.embedded) == 2


# the budget of live sources

def test_without_budget_a_lost_face_is_not_looked_for() -> None:
    world = World()
    t = tracker(world, detect_budget=1.0)  # 1 ms a frame
    t.budget.credit = -1.0  # a second overspent
    out = run(t, world, [[Face(face_shape())]] * 2)
    assert not any(o.detected for o in out) and not any(o.found for o in out)
    empty = World()
    assert run(tracker(empty, detect_budget=0.0), empty, [[]])[0].detected  # 0: no limit


def test_without_budget_an_unconfident_tracked_fit_is_kept_undetected() -> None:
    world = World()
    t = tracker(world, detect_budget=1.0, redetect_every=100)
    run(t, world, [[Face(face_shape())]])
    t.budget.credit = -1.0
    world.faces = [Face(face_shape(), wobble=1.0)]
    obs = t.update(*frame(), index=1)
    assert obs.found and not obs.detected and obs.confidence < 0.3


def test_detections_keep_their_frame_grid_when_frames_are_missing() -> None:
    world = World([Face(face_shape())])
    t = tracker(world, redetect_every=3)
    got = [t.update(*frame(), index=i).detected for i in (0, 1, 5, 6, 7, 9)]
    assert got == [True, False, True, True, False, True]  # slots 0, 1 (3 .. 5), 2 (6 .. 8), 3 (9 ..)


def test_a_lost_face_is_looked_for_once_a_slot_when_frames_are_missing() -> None:
    world = World()
    t = tracker(world, lost_detect_every=3)
    got = [t.update(*frame(), index=i).detected for i in (0, 1, 4, 5, 6, 8, 9)]
    assert got == [True, False, True, False, True, False, True]


def test_the_shrunk_frame_given_is_the_one_scene_cuts_compare() -> None:
    world = World([Face(face_shape())])
    t = tracker(world, redetect_every=100)
    gray, rgb = frame(100)
    assert not t.update(gray, rgb, index=0, small=shrink(gray)).cut
    other = np.full_like(shrink(gray), 200)  # the frame's own picture is unchanged
    obs = t.update(gray, rgb, index=1, small=other)
    assert obs.cut and obs.new_track and obs.detected


def test_a_fit_exactly_at_min_confidence_is_confident() -> None:
    """Fits here agree exactly: confidence 1, and a min_confidence of 1 is met."""
    world = World()
    t = tracker(world, min_confidence=1.0, redetect_every=2)
    hidden = Face(face_shape(), detectable=False)
    out = run(t, world, [[Face(face_shape(), score=0.1)], [hidden], [hidden]])
    assert [o.found for o in out] == [True] * 3 and [o.detected for o in out] == [True, False, True]
    assert all(o.confidence == 1.0 for o in out) and out[0].new_track and not out[2].new_track


def test_a_face_that_comes_up_elsewhere_unconfident_and_unvouched_is_not_taken() -> None:
    world = World()
    t = tracker(world, redetect_every=100)
    run(t, world, [[Face(face_shape(20, 60))]])
    world.faces = [Face(face_shape(200, 150), score=0.5, wobble=1.0)]
    obs = t.update(*frame(), index=1)
    assert obs.detected and not obs.found


def test_the_id_policy_does_not_take_another_id_over_the_followed_face() -> None:
    """The followed face goes undetected for three detections (kept by its fit): its id is
    forgotten, and detected again it has a new one, which ``id`` does not follow."""
    world = World()
    t = tracker(world, person="id", track_id=0, redetect_every=1)
    face = Face(face_shape())
    hidden = Face(face_shape(), detectable=False)
    out = run(t, world, [[face], [hidden], [hidden], [hidden], [face]])
    assert all(o.found for o in out) and [o.face_id for o in out] == [0] * 5
    assert out[4].faces[0].id == 1 and out[4].new_track is False


def test_the_id_policy_does_not_vouch_for_an_unconfident_fit() -> None:
    world = World()
    t = tracker(world, person="id", track_id=0, redetect_every=100)
    run(t, world, [[Face(face_shape())]])
    world.faces = [Face(face_shape(), score=0.2, wobble=1.0)]
    obs = t.update(*frame(), index=1)
    assert obs.detected and not obs.found


def test_of_the_detections_over_the_followed_face_the_one_overlapping_most_is_taken() -> None:
    world = World()
    real = Face(face_shape(), score=0.5)
    t = tracker(world, redetect_every=2)
    run(t, world, [[real], [real]])
    lb = box_of(real.landmarks)

    class Two(Detector):
        def detect(self, gray: np.ndarray) -> list[Detection]:
            wide = np.array([lb[0] - 10, lb[1] - 20, lb[2] + 30, lb[3] + 10], np.float32)  # IoU 0.4 with it, not 0.69
            return [Detection(wide, 2.0)] + super().detect(gray)

    t.detector = Two(world)
    world.fits.clear()
    obs = t.update(*frame(), index=2)
    assert iou(obs.faces[0].box, lb) > 0.2 and iou(obs.faces[1].box, lb) > iou(obs.faces[0].box, lb)  # both over it
    assert obs.detected and obs.found and np.array_equal(obs.landmarks, real.landmarks) and len(obs.faces) == 2
    assert world.fits[0] == pytest.approx(real.detector_box())  # the first fit from its own box
