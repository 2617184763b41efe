"""The flow primitives where the crop matters: the crop box's padding and clipping, the flow
computed on a crop shrunk to ``size``, sampling a shrunk flow and outside the crop, landmarks
moved by a flow that differs from point to point, and the fall-back of tiny faces."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from streamreen_face.track.flow import FlowField, blend, crop_box, gaussian_weights, neighbourhood, propagate, sample_flow


def textured(seed: int = 0, shape: tuple[int, int] = (240, 320)) -> np.ndarray:
    noise = np.random.default_rng(seed).uniform(0, 255, shape).astype(np.uint8)
    return cv2.GaussianBlur(noise, (0, 0), 2.0)


@pytest.mark.parametrize("pad", [0.25, 0.5])
def test_the_crop_box_pads_each_side_by_pad_of_the_points_extent(pad: float) -> None:
    points = np.array([[100.3, 80.6], [160.2, 100.1], [130.0, 90.0]])  # 59.9 wide, 19.5 tall
    x0, y0, x1, y1 = crop_box(points, (480, 640), pad)
    assert crop_box(points, (480, 640)) == crop_box(points, (480, 640), 0.25)  # the default
    assert all(type(v) is int for v in (x0, y0, x1, y1))
    w, h = 59.9, 19.5
    # at least ``pad`` of the extent, and a few pixels more at most
    assert 100.3 - pad * w - 6 <= x0 <= 100.3 - pad * w
    assert 80.6 - pad * h - 6 <= y0 <= 80.6 - pad * h
    assert 160.2 + pad * w <= x1 <= 160.2 + pad * w + 6
    assert 100.1 + pad * h <= y1 <= 100.1 + pad * h + 6


def test_the_crop_box_is_clipped_to_the_image_on_every_side() -> None:
    points = np.array([[2.0, 3.0], [300.0, 230.0]])
    assert crop_box(points, (240, 320)) == (0, 0, 320, 240)
    tall = np.array([[10.0, 200.0], [20.0, 235.0]])  # near the bottom of a wide image
    x0, y0, x1, y1 = crop_box(tall, (240, 320))
    assert y1 == 240 and x1 < 40 and y0 > 180
    wide = np.array([[290.0, 10.0], [318.0, 20.0]])  # near the right of a tall image
    x0, y0, x1, y1 = crop_box(wide, (400, 300))
    assert x1 == 300 and y1 < 40


def test_the_crop_box_is_at_least_two_pixels_a_side() -> None:
    outside = np.array([[340.0, 260.0], [341.0, 261.0]])  # past the right and bottom edges of 320 x 240
    x0, y0, x1, y1 = crop_box(outside, (240, 320))
    assert x1 - x0 >= 2 and y1 - y0 >= 2


@pytest.mark.parametrize("box, size, scale", [((10, 20, 210, 120), 96, 96 / 200), ((30, 5, 80, 205), 50, 50 / 200),
                                              ((10, 20, 60, 70), 96, 1.0), ((10, 20, 210, 120), 0, 1.0)])
def test_the_flow_is_computed_on_the_crop_shrunk_to_size(box: tuple[int, int, int, int], size: int, scale: float) -> None:
    base = textured()
    moved = np.roll(base, 4, axis=1)
    flow, got = FlowField("medium", size).compute(base, moved, box)
    x0, y0, x1, y1 = box
    assert got == pytest.approx(scale) and flow.dtype == np.float32
    assert flow.shape == (round((y1 - y0) * scale), round((x1 - x0) * scale), 2)
    inner = flow[flow.shape[0] // 4 : -flow.shape[0] // 4, flow.shape[1] // 4 : -flow.shape[1] // 4]
    assert np.median(inner[..., 0]) == pytest.approx(4 * scale, abs=0.3 * max(scale, 0.5))  # in shrunk pixels
    assert abs(np.median(inner[..., 1])) < 0.3


def linear_flow(h: int, w: int) -> np.ndarray:
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.dstack([0.1 * xs + 2.0, -0.05 * ys + 1.0]).astype(np.float32)


def test_a_shrunk_flow_is_sampled_at_the_shrunk_place_and_scaled_back() -> None:
    """Crop pixel (x, y) moves by flow[y * scale, x * scale] / scale."""
    flow = linear_flow(40, 50)
    points = np.array([[30.0, 40.0], [70.5, 52.25]], np.float32)  # image coordinates, the crop at (10, 20)
    local = (points - (10, 20)) * 0.5
    want = np.stack([0.1 * local[:, 0] + 2.0, -0.05 * local[:, 1] + 1.0], 1) / 0.5
    one = np.zeros((1, 2), np.float32)
    got = sample_flow(flow, (10, 20), points, one, np.ones(1, np.float32), scale=0.5)
    assert got.dtype == np.float32 and np.allclose(got, want, atol=1e-4)


def test_each_sample_is_taken_at_the_point_plus_its_offset() -> None:
    flow = linear_flow(40, 50)
    points = np.array([[20.0, 20.0]], np.float32)
    offset = np.array([[3.0, -2.0]], np.float32)
    got = sample_flow(flow, (0, 0), points, offset, np.ones(1, np.float32))
    assert np.allclose(got, [[0.1 * 23 + 2.0, -0.05 * 18 + 1.0]], atol=1e-4)


def test_outside_the_crop_samples_clamp_to_its_edge() -> None:
    flow = linear_flow(40, 50)
    points = np.array([[80.0, 10.0], [-30.0, 60.0]], np.float32)
    one = np.zeros((1, 2), np.float32)
    got = sample_flow(flow, (0, 0), points, one, np.ones(1, np.float32))
    assert np.allclose(got, [[0.1 * 49 + 2.0, -0.05 * 10 + 1.0], [2.0, -0.05 * 39 + 1.0]], atol=1e-4)


def test_propagate_follows_a_zoom_on_a_shrunk_crop() -> None:
    """A zoom moves every point differently: the crop's place and its scale must both be right."""
    base = textured(2)
    centre = np.array([160.0, 120.0])
    zoom = cv2.getRotationMatrix2D((160.0, 120.0), 0.0, 1.04)
    moved = cv2.warpAffine(base, zoom, (320, 240), borderMode=cv2.BORDER_REFLECT)
    rng = np.random.default_rng(3)
    points = (centre + rng.uniform(-70, 70, (68, 2))).astype(np.float32)
    offsets = neighbourhood(2, 8)
    field = FlowField("medium", 96)  # a crop of about 180 px: shrunk about 2x
    out = propagate(field, base, points, moved, offsets, gaussian_weights(offsets, 1.0))
    want = centre + (points - centre) * 1.04
    assert out.shape == (68, 2) and out.dtype == np.float32
    assert np.median(np.linalg.norm(out - want, axis=1)) < 0.4
    assert np.median(np.linalg.norm(points - want, axis=1)) > 2.0  # the test moves them


def test_propagate_computes_the_flow_on_a_crop_that_covers_near_too() -> None:
    base = textured(4)
    moved = np.roll(base, 3, axis=0)
    points = np.array([[40.0, 40.0], [60.0, 50.0]], np.float32)
    near = np.array([[250.0, 200.0], [270.0, 210.0]], np.float32)
    offsets = neighbourhood(2, 8)
    weights = gaussian_weights(offsets, 1.0)
    field = FlowField("medium", 96)
    box = crop_box(np.vstack([points, near]), base.shape)
    flow, scale = field.compute(base, moved, box)
    want = points + sample_flow(flow, box[:2], points, offsets, weights, scale)
    assert scale < 0.5 and np.allclose(propagate(field, base, points, moved, offsets, weights, near=near), want, atol=1e-5)
    alone = crop_box(points, base.shape)
    flow, scale = field.compute(base, moved, alone)
    assert np.allclose(propagate(field, base, points, moved, offsets, weights),
                       points + sample_flow(flow, alone[:2], points, offsets, weights, scale), atol=1e-5)


def test_on_a_tiny_face_the_fit_still_wins_far_beyond_the_tolerance() -> None:
    raw = np.zeros((68, 2), np.float32)
    far = raw + np.array([1.0, 0.0], np.float32)  # 1 px on a face 2 px between the eyes: 2.5 tolerances
    out = blend(raw, far, 2.0, weight=0.9, tolerance=0.2)
    assert out.dtype == np.float32 and np.allclose(out, raw, atol=0.01)
    near = raw + 0.02  # well within the tolerance of 0.4 px
    assert np.allclose(blend(raw, near, 2.0, weight=0.9, tolerance=0.2), 0.9 * near, atol=2e-3)


def test_the_default_neighbourhood_is_the_papers_two_circles_of_eight() -> None:
    offsets = neighbourhood()
    assert offsets.dtype == np.float32 and np.array_equal(offsets, neighbourhood(2, 8, 1.0))
    assert offsets.shape == (16, 2) and np.allclose(offsets[8], [2.0, 0.0])


@pytest.mark.parametrize("sigma", [0.5, 2.0])
def test_gaussian_weights_fall_off_with_sigma(sigma: float) -> None:
    offsets = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]], np.float32)
    w = gaussian_weights(offsets, sigma)
    g = np.exp(-np.array([0.0, 1.0, 4.0]) / (2 * sigma**2))
    assert w.dtype == np.float32 and np.allclose(w, g / g.sum(), rtol=1e-6)


def test_flow_fields_default_to_the_fast_preset_on_96_pixels() -> None:
    base = textured(5)
    moved = np.roll(base, 2, axis=1)
    box = (20, 20, 220, 200)
    field = FlowField()
    assert field.size == 96
    flow, scale = field.compute(base, moved, box)
    same, _ = FlowField("fast", 96).compute(base, moved, box)
    assert scale == pytest.approx(96 / 200) and np.array_equal(flow, same)
    for preset in ("ultrafast", "medium"):
        assert FlowField(preset).compute(base, moved, box)[0].shape == flow.shape


@pytest.mark.parametrize("shape", [(280, 270), (279, 269), (301, 257), (150, 120)])
def test_a_crop_shrunk_in_two_steps_is_the_one_step_area_average(shape):
    """A smooth ramp, shrunk to 96 px: the same picture as one area resize, pixel centres in
    the same place (a shifted centre would show as a constant offset on a ramp)."""
    from streamreen_face.track.flow import shrink_by

    y, x = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32)
    ramp = np.clip(40 + 0.5 * x + 0.3 * y, 0, 255).astype(np.uint8)
    scale = 96 / max(shape)
    two_steps = shrink_by(ramp, scale).astype(np.float32)
    one_step = cv2.resize(ramp, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA).astype(np.float32)
    assert abs(two_steps.shape[0] - one_step.shape[0]) <= 1 and abs(two_steps.shape[1] - one_step.shape[1]) <= 1
    h, w = min(two_steps.shape[0], one_step.shape[0]) - 1, min(two_steps.shape[1], one_step.shape[1]) - 1
    assert np.abs(two_steps[1:h, 1:w] - one_step[1:h, 1:w]).max() <= 1.0


def test_a_shrunk_crop_averages_away_a_pattern_finer_than_its_pixels():
    """A 1 px checkerboard shrunk 2.9x is flat grey, as area averaging makes it (sampling
    without averaging would keep a pattern of black and white)."""
    from streamreen_face.track.flow import shrink_by

    checker = ((np.indices((290, 290)).sum(0) % 2) * 255).astype(np.uint8)
    shrunk = shrink_by(checker, 1 / 2.9).astype(np.float32)
    assert np.abs(shrunk[1:-1, 1:-1] - 127.5).max() <= 12
