"""The Poisson solver's parts against direct computations: the sine-transform solve on one
and several channels, the right-hand side from its definition, the box grown to fast
transform lengths, and boxes too thin to have an interior."""

from __future__ import annotations

import numpy as np
import pytest

from streamreen_face.transfer.poisson import _fast_span, blend_box, correction_rhs, solve_box, solve_dirichlet

from .test_transfer import direct_solve


def dense_dirichlet(rhs: np.ndarray) -> np.ndarray:
    """4 f_p - sum of the 4 neighbours = rhs_p with f = 0 outside, solved densely (float64)."""
    h, w = rhs.shape[:2]
    n = h * w
    a = 4 * np.eye(n)
    for y in range(h):
        for x in range(w):
            for yy, xx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                if 0 <= yy < h and 0 <= xx < w:
                    a[y * w + x, yy * w + xx] = -1
    flat = rhs.reshape(n, -1).astype(np.float64)
    return np.linalg.solve(a, flat).reshape(rhs.shape)


@pytest.mark.parametrize("shape", [(7, 9), (6, 5, 1), (8, 6, 2)])
def test_the_sine_transform_solve_is_the_dense_one(shape: tuple[int, ...]) -> None:
    """On a 2-D grid and on grids of one and two channels: float32, to float32 precision."""
    rhs = np.random.default_rng(4).normal(0, 1, shape).astype(np.float32)
    solved = solve_dirichlet(rhs)
    assert solved.dtype == np.float32 and solved.shape == shape
    np.testing.assert_allclose(solved, dense_dirichlet(rhs), atol=1e-5)


def rhs_by_definition(source: np.ndarray, target: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """sum over the edges pq that touch the seam of (d_p - d_q), d = source - target, on the
    box's interior (the module docstring's right-hand side)."""
    d = source.astype(np.float64) - target.astype(np.float64)
    h, w = mask.shape
    out = np.zeros((h - 2, w - 2, d.shape[2]))
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            for yy, xx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                if mask[y, x] or mask[yy, xx]:
                    out[y - 1, x - 1] += d[y, x] - d[yy, xx]
    return out


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_right_hand_side_is_its_definition(dtype: type) -> None:
    """For float32 and float64 pictures, with a seam that reaches the box's edge."""
    rng = np.random.default_rng(6)
    source = rng.uniform(0, 255, (10, 12, 3)).astype(dtype)
    target = rng.uniform(0, 255, (10, 12, 3)).astype(dtype)
    mask = np.zeros((10, 12), bool)
    mask[2:7, 3:9] = True
    mask[5:10, 0:4] = True
    rhs = correction_rhs(source, target, mask)
    assert rhs.dtype == np.float32 and rhs.shape == (8, 10, 3)
    np.testing.assert_allclose(rhs, rhs_by_definition(source, target, mask), atol=2e-3)


def five_smooth(n: int) -> bool:
    """Whether n has no prime factor above 5."""
    for p in (2, 3, 5):
        while n % p == 0:
            n //= p
    return n == 1


@pytest.mark.parametrize("size", [40, 97])
def test_the_span_grows_to_the_shortest_fast_length_within_the_image(size: int) -> None:
    """The grown span holds the clipped one, stays in [0, size), grows at its end first,
    and its interior + 1 (length - 1) is the shortest length >= the clipped one's that has
    no prime factor above 5 (pocketfft's fast real lengths), unless the image is shorter."""
    for lo in range(-4, size - 3, 3):
        for hi in range(lo + 4, size + 5, 4):
            clo, chi = max(lo, 0), min(hi, size)
            if chi - clo < 3:
                continue
            lo2, hi2 = _fast_span(lo, hi, size)
            assert 0 <= lo2 <= clo and chi <= hi2 <= size, (lo, hi, lo2, hi2)
            wanted = next(n for n in range(chi - clo, 10 * size) if five_smooth(n - 1))
            assert hi2 - lo2 == min(wanted, size), (lo, hi, lo2, hi2)
            if hi2 < size:
                assert lo2 == clo, (lo, hi, lo2, hi2)


def test_the_blend_box_grows_the_rectangle_by_two_pixels_by_default() -> None:
    """A 12 px rectangle grown by 2 a side is 16 px, whose interior + 1 (15) is fast
    already: (y0, y1, x0, x1) exactly; a wider margin grows it further; cut by the image's
    height or width, each axis is clipped to its own and grown back into the image."""
    assert blend_box((10, 20, 12, 12), (200, 200)) == (18, 34, 8, 24)
    assert blend_box((10, 20, 12, 12), (200, 200), margin=4) == (16, 37, 6, 27)
    assert blend_box((10, 20, 12, 12), (30, 200)) == (17, 30, 8, 24)  # rows clipped by the image's height, grown upwards
    assert blend_box((20, 10, 12, 12), (200, 30)) == (8, 24, 17, 30)  # columns by its width


def test_a_box_without_an_interior_is_the_target() -> None:
    """Two rows or two columns: nothing to solve, the target comes back as float32."""
    rng = np.random.default_rng(8)
    for shape in ((2, 9, 3), (9, 2, 3), (2, 2, 3)):
        target = rng.uniform(0, 255, shape)
        source = rng.uniform(0, 255, shape)
        out = solve_box(source, target, np.ones(shape[:2], bool))
        assert out.dtype == np.float32
        np.testing.assert_allclose(out, target, rtol=1e-6)


@pytest.mark.parametrize("shape", [(3, 9, 3), (9, 3, 3), (8, 10, 1)])
def test_thin_and_single_channel_boxes_are_solved(shape: tuple[int, int, int]) -> None:
    """A box three pixels high or wide has a one-pixel interior to solve, and so does a
    one-channel box: as the direct sparse solve, in float32 for float64 input."""
    rng = np.random.default_rng(9)
    source = rng.uniform(0, 1, shape)
    target = rng.uniform(0, 1, shape)
    mask = np.zeros(shape[:2], bool)
    mask[1:-1, 1:-1] = True
    out = solve_box(source, target, mask)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, direct_solve(source, target, mask), atol=1e-5)
