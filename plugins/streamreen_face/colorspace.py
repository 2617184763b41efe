"""The perception-based colour space of Chong, Gortler and Zickler (SIGGRAPH 2008).

F(x) = A ln(B x) on linear CIE XYZ (D65) from linearized sRGB, ln per component; the
inverse is B^-1 exp(A^-1 F). B x is clamped to at least ``FLOOR`` before the log so black
pixels stay finite.
"""

from __future__ import annotations

import numpy as np

B = np.array([[0.9465229, 0.2946927, -0.1313419], [-0.1179179, 0.9929960, 0.007371554], [0.09230461, -0.04645794, 0.9946464]])
A = np.array([[27.07439, -22.80783, -1.806681], [-5.646736, -7.722125, 12.86503], [-4.163133, -4.579428, -4.576049]])
B_INV = np.linalg.inv(B)
A_INV = np.linalg.inv(A)
RGB_TO_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750], [0.0193339, 0.1191920, 0.9503041]])
XYZ_TO_RGB = np.linalg.inv(RGB_TO_XYZ)
FLOOR = 1e-4

_FORWARD = B @ RGB_TO_XYZ  # linear RGB -> B x
_BACKWARD = XYZ_TO_RGB @ B_INV


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] to linear RGB (the IEC 61966-2-1 curve)."""
    c = np.asarray(c, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """Linear RGB to sRGB in [0, 1] (values outside [0, 1] are clipped first)."""
    c = np.clip(np.asarray(c, np.float32), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055).astype(np.float32)


_LINEAR_LUT = srgb_to_linear(np.arange(256) / 255.0).astype(np.float64)


def to_perceptual(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) RGB (uint8, or float in [0, 1]) to (..., 3) float32 F = A ln(B XYZ).
    uint8 goes through a 256-entry table of the sRGB curve; floats are computed in float64."""
    x = np.asarray(rgb)
    if x.dtype == np.uint8:
        c = _LINEAR_LUT[x].astype(np.float32)
        bx = c @ _FORWARD.T.astype(np.float32)
        np.maximum(bx, FLOOR, out=bx)
        return np.log(bx) @ A.T.astype(np.float32)
    x = x.astype(np.float64)
    c = np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    bx = c @ _FORWARD.T
    return (np.log(np.maximum(bx, FLOOR)) @ A.T).astype(np.float32)


def from_perceptual(f: np.ndarray, *, exact: bool = True) -> np.ndarray:
    """(..., 3) F back to (..., 3) float32 sRGB in [0, 1] (clipped). ``exact`` computes in
    float64; otherwise float32 with the sRGB curve from a 4096-entry table (within 1/1000,
    a quarter of an 8-bit step), which is what the blender needs."""
    if exact:
        bx = np.exp(np.asarray(f, np.float64) @ A_INV.T)
        c = np.clip(bx @ _BACKWARD.T, 0.0, 1.0)
        return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055).astype(np.float32)
    bx = np.exp(np.asarray(f, np.float32) @ A_INV.T.astype(np.float32))
    c = bx @ _BACKWARD.T.astype(np.float32)
    np.clip(c, 0.0, 1.0, out=c)
    return _SRGB_LUT[(c * (len(_SRGB_LUT) - 1) + 0.5).astype(np.int32)]


_SRGB_LUT = linear_to_srgb(np.linspace(0.0, 1.0, 4096)).astype(np.float32)
