"""The sRGB transfer curves (IEC 61966-2-1) called directly, against the standard's formula
in float64, and the 8-bit output's clipping of colours outside the gamut."""

from __future__ import annotations

import numpy as np

from streamreen_face.transfer.colorspace import _FORWARD, A, linear_to_srgb, perceptual_to_rgb8, srgb_to_linear, to_perceptual

ENCODED = np.array([0.0, 0.001, 0.02, 0.04045, 0.0405, 0.1, 0.25, 0.5, 0.73, 0.9, 1.0])
LINEAR = np.array([0.0, 0.0001, 0.002, 0.0031308, 0.0032, 0.01, 0.1, 0.214, 0.5, 0.8, 1.0])


def iec_to_linear(c: np.ndarray) -> np.ndarray:
    """The standard's decoding: linear up to 0.04045 (inclusive), the 2.4 power above."""
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def iec_to_srgb(c: np.ndarray) -> np.ndarray:
    """The standard's encoding: linear up to 0.0031308 (inclusive), the 1 / 2.4 power above."""
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def test_decoding_is_the_standards_curve_in_float32() -> None:
    """srgb_to_linear gives the IEC curve to float32 precision, as float32, on both
    segments and at the threshold, where the linear segment applies."""
    out = srgb_to_linear(ENCODED)
    assert out.dtype == np.float32 and out.shape == ENCODED.shape
    np.testing.assert_allclose(out, iec_to_linear(ENCODED), rtol=3e-7, atol=0)


def test_encoding_is_the_standards_curve_in_float32() -> None:
    """linear_to_srgb gives the IEC curve to float32 precision, as float32."""
    out = linear_to_srgb(LINEAR)
    assert out.dtype == np.float32 and out.shape == LINEAR.shape
    np.testing.assert_allclose(out, iec_to_srgb(LINEAR), rtol=3e-7, atol=0)


def test_encoding_clips_to_the_unit_range_first() -> None:
    """Linear values below 0 encode as 0 and above 1 as 1."""
    out = linear_to_srgb(np.array([-0.5, -1e-3, 1.0001, 2.0, 7.5]))
    np.testing.assert_allclose(out, [0, 0, 1, 1, 1], atol=1e-6)


def test_the_curves_invert_each_other() -> None:
    """Encoding what was decoded gives the sRGB value back (float32 precision)."""
    levels = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(linear_to_srgb(srgb_to_linear(levels)), levels, atol=2e-6)


def test_out_of_gamut_channels_clip_to_black_and_white() -> None:
    """A perceptual colour whose linear RGB lies below 0 or above 1 in a channel comes out
    0 or 255 there, and its in-gamut channel at its own sRGB level."""
    linear = np.array([[-0.04, 0.5, 1.3], [1.4, 0.2, -0.02]])
    bx = linear @ _FORWARD.T
    assert (bx > 0).all()  # the log is defined: the colour is representable in F
    f = (np.log(bx) @ A.T).astype(np.float32).reshape(1, 2, 3)
    out = perceptual_to_rgb8(f)
    assert out.dtype == np.uint8
    expected = np.round(iec_to_srgb(np.clip(linear, 0, 1)) * 255).reshape(1, 2, 3)
    np.testing.assert_allclose(out.astype(int), expected, atol=1)
    assert out[0, 0, 0] == 0 and out[0, 0, 2] == 255 and out[0, 1, 0] == 255 and out[0, 1, 2] == 0


def test_the_float_path_returns_float32() -> None:
    """Float RGB (any shape) is computed in float64 and returned as float32, as 8-bit is."""
    rgb = np.random.default_rng(23).uniform(0, 1, (4, 3))
    out = to_perceptual(rgb)
    assert out.dtype == np.float32 and out.shape == (4, 3)
    np.testing.assert_allclose(out, np.log(np.maximum(iec_to_linear(rgb) @ _FORWARD.T, 1e-4)) @ A.T, rtol=1e-6, atol=1e-5)
