"""The correction over a stream (correction.py): which frames are key frames, what causal
and bidirectional modes emit and when, how a lost face or a new track restarts the chain,
and the per-point flow weights of one real flow step."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.layout import EYELIDS, INNER_LIPS, expression_measures, inter_ocular
from streamreen_face.track.correction import CorrectionParams, Corrected, Corrector
from streamreen_face.track.flow import FlowField, blend, gaussian_weights, neighbourhood, propagate
from streamreen_face.track.tracking import Observation

from .fakes import face_shape


def with_mouth(open_iod: float) -> np.ndarray:
    """The test shape with its inner lips (62 above 66) ``open_iod`` inter-ocular distances apart."""
    shape = face_shape().astype(np.float64)
    shape[66] = shape[62] + (0.0, open_iod * float(inter_ocular(shape)))
    return shape.astype(np.float32)


class Shifting(Corrector):
    """A corrector whose flow step is known: the gray images carry their frame index, and a
    step lands 1 px right of the fit forward in time, 1 px left backward."""

    def _step(self, gray0: np.ndarray, points0: np.ndarray, gray: np.ndarray, raw: np.ndarray) -> np.ndarray:
        direction = np.sign(float(gray[0, 0]) - float(gray0[0, 0]))
        return (raw + np.array([direction, 0.0], np.float32)).astype(np.float32)


def gray_of(t: int) -> np.ndarray:
    return np.full((8, 8), t, np.uint8)


def observe(landmarks: np.ndarray | None = None, confidence: float = 0.9, new_track: bool = False) -> Observation:
    if landmarks is None:
        return Observation(False)
    return Observation(True, landmarks=landmarks, confidence=confidence, new_track=new_track)


def keys(params: CorrectionParams, script: list[Observation]) -> list[bool]:
    corrector = Shifting(params)
    return [c.key for t, obs in enumerate(script) for c in corrector.push(t, gray_of(t), obs)]


def test_the_shape_opens_its_mouth_as_asked() -> None:
    assert float(expression_measures(with_mouth(0.125))["mouth_open"]) == 0.125  # exactly: 5 px over 40


def test_a_mouth_open_exactly_key_mouth_is_neutral() -> None:
    params = CorrectionParams(key_mouth=0.125, min_key_gap=1, max_key_gap=30)
    assert keys(params, [observe(with_mouth(0.125))] * 3) == [True, True, True]
    assert keys(params, [observe(with_mouth(0.25))] * 3) == [True, False, False]


def test_the_first_confident_frame_of_a_track_is_a_key_frame() -> None:
    params = CorrectionParams(key_confidence=0.7)
    assert keys(params, [observe(with_mouth(0.5), 0.69), observe(with_mouth(0.5), 0.7)]) == [False, True]
    assert keys(params, [observe(with_mouth(0.5), 0.9)]) == [True]  # whatever its expression


def test_key_frames_are_neutral_confident_and_at_least_min_key_gap_apart() -> None:
    params = CorrectionParams(key_mouth=0.08, min_key_gap=3, max_key_gap=30, key_confidence=0.7)
    neutral, open_ = with_mouth(0.08), with_mouth(0.2)
    script = [observe(neutral)] * 4 + [observe(open_)] * 2 + [observe(neutral, 0.6), observe(neutral)] + [observe(neutral)] * 3
    assert keys(params, script) == [True, False, False, True, False, False, False, True, False, False, True]


def test_after_max_key_gap_the_next_confident_frame_is_a_key_frame_whatever_the_mouth() -> None:
    params = CorrectionParams(key_mouth=0.08, min_key_gap=2, max_key_gap=4)
    open_ = with_mouth(0.3)
    script = [observe(open_)] * 4 + [observe(open_, 0.5), observe(open_)] + [observe(open_)] * 4
    assert keys(params, script) == [True, False, False, False, False, True, False, False, False, True]


def test_causal_mode_emits_each_frame_at_once_along_the_forward_chain() -> None:
    corrector = Shifting(CorrectionParams(min_key_gap=5))
    fit = face_shape()
    first = corrector.push(0, gray_of(0), observe(fit))
    assert len(first) == 1 and first[0].index == 0 and first[0].key
    assert np.array_equal(first[0].landmarks, fit) and np.array_equal(first[0].raw, fit)  # a new chain holds the fit
    for t in (1, 2):
        (c,) = corrector.push(t, gray_of(t), observe(fit))
        assert c.index == t and not c.key and np.array_equal(c.raw, fit)
        assert np.allclose(c.landmarks, fit + (1, 0)) and c.causal is c.landmarks
    assert corrector.flush() == []


def test_a_lost_face_restarts_the_chain_from_the_next_fit() -> None:
    corrector = Shifting(CorrectionParams())
    fit = face_shape()
    corrector.push(0, gray_of(0), observe(fit))
    (gone,) = corrector.push(1, gray_of(1), observe(None))
    assert (gone.index, gone.landmarks, gone.raw, gone.key, gone.causal) == (1, None, None, False, None)
    (back,) = corrector.push(2, gray_of(2), observe(fit, 0.5))
    assert np.array_equal(back.landmarks, fit) and not back.key  # not confident: the chain starts without a key frame
    (more,) = corrector.push(3, gray_of(3), observe(fit))
    assert np.allclose(more.landmarks, fit + (1, 0)) and more.key  # the track's first confident frame
    no_points = Observation(True, landmarks=None, confidence=0.9)
    assert corrector.push(4, gray_of(4), no_points)[0].landmarks is None


def test_a_new_track_restarts_the_chain() -> None:
    corrector = Shifting(CorrectionParams())
    fit = face_shape()
    corrector.push(0, gray_of(0), observe(fit))
    corrector.push(1, gray_of(1), observe(fit))
    (c,) = corrector.push(2, gray_of(2), observe(fit, new_track=True))
    assert np.array_equal(c.landmarks, fit) and c.key


def test_bidirectional_mode_waits_for_the_next_key_frame() -> None:
    params = CorrectionParams(key_mouth=1.0, min_key_gap=3, max_key_gap=30)
    corrector = Shifting(params, bidirectional=True)
    fit = face_shape()
    out = [corrector.push(t, gray_of(t), observe(fit)) for t in range(4)]
    assert [len(o) for o in out] == [1, 0, 0, 3]
    assert [c.index for c in out[3]] == [1, 2, 3] and [c.key for c in out[3]] == [False, False, True]
    assert np.allclose(out[3][2].landmarks, fit + (1, 0))  # the key frame: its forward chain
    assert all(np.array_equal(c.raw, fit) and c.landmarks.dtype == np.float32 for c in out[3])
    for c, a in zip(out[3][:2], (1 / 3, 2 / 3)):
        assert np.allclose(c.landmarks, fit + ((1 - a) - a, 0), atol=1e-5) and np.allclose(c.causal, fit + (1, 0))


class Chained(Corrector):
    """A corrector whose flow is exact: pictures carry their frame index, and a step moves
    the previous points 1 px right per frame forward in time (left backward), whatever the fit."""

    def _step(self, gray0: np.ndarray, points0: np.ndarray, gray: np.ndarray, raw: np.ndarray) -> np.ndarray:
        return (points0 + np.array([float(gray[0, 0]) - float(gray0[0, 0]), 0.0], np.float32)).astype(np.float32)


def test_the_backward_chain_runs_from_the_key_frames_corrected_landmarks() -> None:
    """With an exact flow the two chains agree: frame t is the first fit moved t px."""
    corrector = Chained(CorrectionParams(key_mouth=1.0, min_key_gap=4, max_key_gap=30), bidirectional=True)
    fit = face_shape()
    out = [c for t in range(9) for c in corrector.push(t, gray_of(t), observe(fit))] + corrector.flush()
    assert [c.index for c in out] == list(range(9)) and [c.index for c in out if c.key] == [0, 4, 8]
    for c in out:
        assert np.allclose(c.landmarks, fit + (c.index, 0), atol=1e-5), c.index


def test_bidirectional_mode_gives_up_waiting_after_max_key_gap_frames() -> None:
    params = CorrectionParams(key_mouth=0.0, min_key_gap=2, max_key_gap=3, key_confidence=0.95)
    corrector = Shifting(params, bidirectional=True)
    fit = with_mouth(0.3)
    out = [corrector.push(t, gray_of(t), observe(fit)) for t in range(5)]
    assert [len(o) for o in out] == [1, 0, 0, 3, 0]
    assert [c.index for c in out[3]] == [1, 2, 3]
    assert all(np.allclose(c.landmarks, fit + (1, 0)) and c.key is False for c in out[3])  # forward chain only
    assert all(np.array_equal(c.raw, fit) for c in out[3])
    flushed = corrector.flush()
    assert [c.index for c in flushed] == [4] and np.allclose(flushed[0].landmarks, fit + (1, 0))


def test_bidirectional_frames_waiting_when_the_face_is_lost_come_out_forward_only() -> None:
    corrector = Shifting(CorrectionParams(key_mouth=1.0, min_key_gap=5), bidirectional=True)
    fit = face_shape()
    out = [corrector.push(t, gray_of(t), observe(fit)) for t in range(3)]
    assert [len(o) for o in out] == [1, 0, 0]
    lost = corrector.push(3, gray_of(3), observe(None))
    assert [c.index for c in lost] == [1, 2, 3] and lost[2].landmarks is None
    assert all(np.allclose(c.landmarks, fit + (1, 0)) and np.array_equal(c.raw, fit) for c in lost[:2])
    assert corrector.flush() == []


def test_a_result_without_a_causal_chain_is_its_own() -> None:
    points = face_shape()
    assert Corrected(0, points, points, True).causal is points
    other = points + 1
    assert Corrected(0, points, points, False, other).causal is other


def textured(seed: int = 0, shape: tuple[int, int] = (240, 320)) -> np.ndarray:
    noise = np.random.default_rng(seed).uniform(0, 255, shape).astype(np.uint8)
    return cv2.GaussianBlur(noise, (0, 0), 2.5)


def waved(image: np.ndarray) -> np.ndarray:
    """The picture moved 2 px right, give or take 1.5 px in waves 12 px tall: a flow that
    varies within a landmark's neighbourhood."""
    h, w = image.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    return cv2.remap(image, xs - 2 - 1.5 * np.sin(ys * 2 * np.pi / 12), ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


@pytest.mark.parametrize("weights", [(0.9, 0.5, 0.5), (0.6, 0.2, 1.0)])
def test_one_flow_step_blends_the_flow_with_the_fit_point_by_point(weights: tuple[float, float, float]) -> None:
    """The picture moves about 2 px right and the fit stays: each point moves by its own
    share of the flow, inner lips and eyelids by theirs; the step equals propagate (with
    the neighbourhood and crop size asked for) then blend."""
    flow_weight, lips, lids = weights
    params = CorrectionParams(flow_weight=flow_weight, inner_lip_weight=lips, eyelid_weight=lids, flow_tolerance=5.0,
                              r=3, p=6, sigma=1.5, spacing=2.0, flow_preset="medium", flow_size=64)
    base = textured()
    moved = waved(base)
    fit = face_shape(120, 90)
    corrector = Corrector(params)
    corrector.push(0, base, observe(fit))
    (c,) = corrector.push(1, moved, observe(fit))
    shift = c.landmarks[:, 0] - fit[:, 0]
    share = np.full(68, flow_weight)
    share[INNER_LIPS], share[EYELIDS] = lips, lids
    assert np.allclose(shift, 2 * share, atol=0.6 * share + 0.1)
    offsets = neighbourhood(3, 6, 2.0)
    reference = blend(fit, propagate(FlowField("medium", 64), base, fit, moved, offsets, gaussian_weights(offsets, 3.0), near=fit),
                      float(inter_ocular(fit)), weight=share.astype(np.float32), tolerance=5.0)
    assert np.allclose(c.landmarks, reference, atol=1e-4)


def test_the_flow_crop_also_covers_the_new_fit() -> None:
    """The fit moved far from the previous landmarks: the flow is computed where it is too
    (``near``), so the flow along the picture's motion is found for the old points."""
    params = CorrectionParams(flow_tolerance=100.0, flow_size=0, flow_preset="medium")
    base = textured(1)
    moved = np.roll(base, 3, axis=1)
    fit = face_shape(40, 40)
    far = face_shape(230, 170)
    corrector = Corrector(params)
    corrector.push(0, base, observe(fit))
    offsets = neighbourhood(params.r, params.p, params.spacing)
    weights = gaussian_weights(offsets, params.sigma * params.spacing)
    share = np.full(68, params.flow_weight, np.float32)
    share[INNER_LIPS], share[EYELIDS] = params.inner_lip_weight, params.eyelid_weight
    flow = FlowField("medium", 0)
    covering = blend(far, propagate(flow, base, fit, moved, offsets, weights, near=far), float(inter_ocular(far)),
                     weight=share, tolerance=100.0)
    (c,) = corrector.push(1, moved, observe(far))
    assert np.allclose(c.landmarks, covering, atol=1e-4)
