"""The landmark layout's measurements and the affine alignment, on shapes whose answers are
worked out by hand."""

import numpy as np
import pytest

from streamreen_face.align import apply_affine, fit_affine
from streamreen_face.layout import (EYELIDS, INNER_LIPS, JAW, LEFT_BROW, LEFT_EYE, MOUTH, N_POINTS, NOSE, OUTER_LIPS,
                                    RIGHT_BROW, RIGHT_EYE, box_of, expression_measures, inter_ocular, iou, jitter)


def drawn_face() -> np.ndarray:
    """(68, 2) float64: eyes centred at (30, 50) and (70, 50) (40 apart), each lid pair
    8 px open on the right eye and 4 px on the left, brows 20 px above the eyes, the mouth
    30 px wide and its inner lips 6 px open."""
    p = np.zeros((N_POINTS, 2))
    p[JAW] = np.stack([np.linspace(10, 90, 17), np.full(17, 90.0)], 1)
    p[RIGHT_BROW] = np.stack([np.linspace(22, 38, 5), np.full(5, 30.0)], 1)
    p[LEFT_BROW] = np.stack([np.linspace(62, 78, 5), np.full(5, 30.0)], 1)
    p[NOSE] = np.stack([np.full(9, 50.0), np.linspace(50, 70, 9)], 1)
    for eye, centre, half_open in ((RIGHT_EYE, 30.0, 4.0), (LEFT_EYE, 70.0, 2.0)):
        # corners 0 and 3, upper lid 1 and 2, lower lid 5 and 4 below them
        p[eye] = [(centre - 6, 50), (centre - 2, 50 - half_open), (centre + 2, 50 - half_open),
                  (centre + 6, 50), (centre + 2, 50 + half_open), (centre - 2, 50 + half_open)]
    p[OUTER_LIPS] = [(35 + 30 * k / 11, 80) for k in range(12)]
    p[48], p[54] = (35, 80), (65, 80)
    p[INNER_LIPS] = [(40, 80), (45, 77), (50, 77), (55, 77), (60, 80), (55, 83), (50, 83), (45, 83)]
    return p


def test_the_index_sets_cover_the_layout_once():
    groups = [JAW, RIGHT_BROW, LEFT_BROW, NOSE, RIGHT_EYE, LEFT_EYE, OUTER_LIPS, INNER_LIPS]
    assert np.array_equal(np.sort(np.concatenate(groups)), np.arange(N_POINTS))
    assert np.array_equal(MOUTH, np.concatenate([OUTER_LIPS, INNER_LIPS]))
    assert set(EYELIDS) == set(RIGHT_EYE[[1, 2, 4, 5]]) | set(LEFT_EYE[[1, 2, 4, 5]])


def test_inter_ocular_is_the_distance_of_the_eye_centres_for_one_shape_and_a_batch():
    face = drawn_face()
    assert inter_ocular(face) == pytest.approx(40.0)
    tilted = face.copy()
    tilted[LEFT_EYE] += (0.0, 30.0)  # the left eye 30 px lower: 40-30-50
    batch = np.stack([face, tilted, face * 2])
    assert inter_ocular(batch) == pytest.approx([40.0, 50.0, 80.0])


def test_expression_measures_are_the_drawn_distances_over_the_eye_distance():
    measures = expression_measures(drawn_face())
    assert measures["mouth_open"] == pytest.approx(6 / 40)
    assert measures["mouth_width"] == pytest.approx(30 / 40)
    assert measures["eye_open_right"] == pytest.approx(8 / 40)
    assert measures["eye_open_left"] == pytest.approx(4 / 40)
    assert measures["brow_height"] == pytest.approx(20 / 40)


def test_expression_measures_do_not_change_with_scale_and_work_on_batches():
    face = drawn_face()
    batch = expression_measures(np.stack([face, face * 3 + 7]))
    for name, value in expression_measures(face).items():
        assert batch[name].shape == (2,)
        assert batch[name] == pytest.approx([value, value]), name


def test_jitter_is_the_mean_second_difference_over_the_eye_distance():
    face = drawn_face()
    still = np.stack([face] * 5)
    assert jitter(still) == pytest.approx(0.0)
    steady = np.stack([face + 3.0 * t for t in range(5)])  # constant speed: no second difference
    assert jitter(steady) == pytest.approx(0.0, abs=1e-9)
    shaken = still.copy()
    shaken[2] += (4.0, 0.0)  # one frame 4 px off: second differences 4, -8, 4 px at t = 1, 2, 3
    assert jitter(shaken) == pytest.approx((4 + 8 + 4) / 3 / 40)


def test_jitter_leaves_out_frames_without_a_face():
    face = drawn_face()
    shaken = np.stack([face] * 6)
    shaken[2] += (4.0, 0.0)
    lost = shaken.copy()
    lost[0] = np.nan  # only the second difference at t = 1 reads it: 8, 4 and 0 px are left
    assert jitter(lost) == pytest.approx((8 + 4 + 0) / 3 / 40)


def test_box_of_is_the_points_extent_as_float32():
    box = box_of(np.array([[3.0, 9.0], [-1.0, 4.0], [7.5, 5.0]]))
    assert box.dtype == np.float32
    assert box.tolist() == [-1.0, 4.0, 7.5, 9.0]


@pytest.mark.parametrize("a, b, expected", [
    ((0, 0, 10, 10), (0, 0, 10, 10), 1.0),
    ((0, 0, 10, 10), (5, 0, 15, 10), 50 / 150),
    ((0, 0, 10, 10), (2, 3, 6, 5), 8 / 100),  # one inside the other
    ((0, 0, 10, 10), (10, 0, 20, 10), 0.0),  # touching
    ((0, 0, 10, 10), (12, 12, 20, 20), 0.0),
    ((0, 0, 10, 10), (3, 11, 7, 20), 0.0),  # overlapping in x only
    ((0, 0, 0, 0), (0, 0, 0, 0), 0.0),  # empty boxes
])
def test_iou_of_boxes(a, b, expected):
    assert iou(np.array(a, float), np.array(b, float)) == pytest.approx(expected)
    assert iou(np.array(b, float), np.array(a, float)) == pytest.approx(expected)


def test_an_affine_fit_recovers_the_transform_and_applies_to_batches():
    rng = np.random.default_rng(3)
    src = rng.uniform(0, 100, (20, 2))
    m = np.array([[1.2, -0.3, 5.0], [0.4, 0.9, -7.0]])
    dst = src @ m[:, :2].T + m[:, 2]
    fit = fit_affine(src, dst)
    assert fit.shape == (2, 3) and fit.dtype == np.float64
    assert fit == pytest.approx(m)
    moved = apply_affine(m, np.stack([src, src + 1]))
    assert moved.dtype == np.float32 and moved.shape == (2, 20, 2)
    assert moved[0] == pytest.approx(dst.astype(np.float32), abs=1e-4)
    assert moved[1] == pytest.approx((dst + m[:, :2].sum(1)).astype(np.float32), abs=1e-4)


def test_an_affine_fit_is_the_least_squares_one_on_noisy_points():
    rng = np.random.default_rng(4)
    src = rng.uniform(0, 100, (30, 2))
    dst = src * 1.1 + rng.normal(0, 1.0, src.shape)
    fit = fit_affine(src, dst)
    residual = np.linalg.norm(apply_affine(fit, src) - dst, axis=1) ** 2
    for nudge in ([[0.01, 0, 0], [0, 0, 0]], [[0, 0, 0.5], [0, 0, 0]], [[0, 0, 0], [0, -0.01, 0]]):
        worse = np.linalg.norm(apply_affine(fit + np.array(nudge), src) - dst, axis=1) ** 2
        assert worse.sum() > residual.sum()


def test_a_face_under_a_pixel_between_the_eyes_still_measures_by_its_own_size():
    """The guard against a zero eye distance must not change a tiny but real face."""
    tiny = drawn_face() / 100  # 0.4 px between the eyes
    for name, value in expression_measures(drawn_face()).items():
        assert expression_measures(tiny)[name] == pytest.approx(value), name


def test_boxes_under_a_pixel_in_area_still_overlap():
    a = np.array([0.0, 0.0, 0.5, 0.5])
    assert iou(a, a) == pytest.approx(1.0)
    assert iou(a, np.array([0.25, 0.0, 0.75, 0.5])) == pytest.approx(1 / 3)


def test_float32_landmarks_far_from_the_origin_are_measured_in_double_precision():
    """Footage coordinates arrive as float32; the measures, the jitter and the affine fit
    work in float64, so a face at x = 20000 measures as it does at the origin."""
    rng = np.random.default_rng(5)
    face = drawn_face() + rng.uniform(0, 1, (N_POINTS, 2)) / 3
    far = (face + 20000.0).astype(np.float32)
    near = far.astype(np.float64) - 20000.0
    for name, value in expression_measures(near).items():
        assert expression_measures(far)[name] == pytest.approx(value, rel=1e-9), name
    track = np.stack([far, far + np.float32(0.01), far])
    assert jitter(track) == pytest.approx(jitter(track.astype(np.float64)), rel=1e-9)
    shifted = (far + np.float32(1 / 3)).astype(np.float32)
    fit = fit_affine(far, shifted)
    exact = fit_affine(far.astype(np.float64), shifted.astype(np.float64))
    assert fit == pytest.approx(exact, rel=1e-9, abs=1e-9)
    assert apply_affine(exact, far) == pytest.approx(apply_affine(exact, far.astype(np.float64)), abs=0)
