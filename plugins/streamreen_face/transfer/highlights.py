"""The result's skin kept within the brightness the actor's light allows around it.

The Poisson membrane carries the user's face to the actor's colour at the seam, but inside it
the user's own local contrast stays: a face filmed in dim directional light has a lit cheek
top under a shaded eye ring, and brightened to a flat-lit actor that cheek comes out whiter
than any skin the actor's light gives (the pale crescents under d3.mp4's eyes, a window's
stripe down s18.mp4's nose). :func:`bounded_brightness` measures the actor's skin lightness
locally, the brightest of its skin within a tenth of the eyes' distance (and never less
than its skin's mean over half of it), and softly compresses the result's skin wherever it
is brighter than that. Pure functions on arrays of one
box in the perceptual space of :mod:`.colorspace`.
"""

from __future__ import annotations

import cv2
import numpy as np

from .colorspace import A, A_INV
from .lowpass import smooth_within

ENVELOPE_SCALE = 0.1  # inter-ocular distances: the reach of the actor's skin whose brightest a pixel may match
WIDE_SCALE = 0.5  # inter-ocular distances: the actor's skin's mean over the face's wider light, under which the bound never is
KNEE = 0.05  # ln lightness: how far past that the result may still go, approached softly
SHADING_SCALE = 0.03  # inter-ocular distances: the correction is smoothed over this, so that pores and grain keep their contrast
COLOUR_SCALE = 0.1  # ln lightness: a pixel made darker by this takes 63% of the colour of the skin around it
GRAIN_SIGMA = 1.5  # px: the actor's picture is smoothed by this first, so that its grain is not its brightest skin

# ln(B x) = A^-1 F: the mean of the three is the log of an overall lightness, and adding
# t * A 1 to F multiplies the linear colour by e^t, which moves that lightness by exactly t
_LIGHTNESS = (A_INV.mean(0)).astype(np.float32)
_BRIGHTER = (A @ np.ones(3)).astype(np.float32)


def lightness(picture: np.ndarray) -> np.ndarray:
    """(h, w) float32 ln lightness of a (h, w, 3) picture in the perceptual space."""
    return picture @ _LIGHTNESS


def bounded_brightness(result: np.ndarray, fixed: np.ndarray, user: np.ndarray, actor: np.ndarray, iod: float,
                       share: float = 1.0) -> np.ndarray:
    """(h, w, 3) float32: ``result`` (h, w, 3), in the perceptual space, with its skin
    (``user`` (h, w) float32 weights in [0, 1]) made no brighter than the actor's skin allows
    around each pixel: the brightest of the actor's skin (``actor`` weights at least one
    half, over ``fixed`` (h, w, 3)) within ENVELOPE_SCALE inter-ocular distances (``iod``
    px). What lies past that is compressed softly to at most KNEE; the correction is a
    lightness change smoothed over SHADING_SCALE, so that the skin's own fine detail is kept,
    and a pixel made darker takes on the colour of the skin around it that was not (by
    COLOUR_SCALE), as a highlight washes the skin's colour out. Nowhere is the bound below
    the actor's own lightness there, nor below the mean of the actor's skin over WIDE_SCALE
    (which alone bounds where no skin of the actor's is that near). ``share`` (0..1) scales
    the correction."""
    if share <= 0 or not (actor >= 0.5).any() or user.sum() < 1:
        return result
    # everything but the colour's own detail is smooth: it is worked out at half size
    h, w = user.shape
    half = (max(1, w // 2), max(1, h // 2))
    small = lambda x: cv2.resize(x, half, interpolation=cv2.INTER_AREA)  # noqa: E731
    l_result = lightness(result)
    user_s, actor_s = small(user.astype(np.float32)), small(actor.astype(np.float32))
    l_result_s, l_fixed_s = small(l_result), small(lightness(fixed))
    scale = half[0] / w
    trusted = actor_s >= 0.5
    if not trusted.any():
        return result
    radius = max(1, int(round(ENVELOPE_SCALE * iod * scale)))
    l_actor = cv2.GaussianBlur(l_fixed_s, (0, 0), max(GRAIN_SIGMA * scale, 0.5))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    floor = np.float32(l_actor[trusted].min() - 1)
    brightest = cv2.dilate(np.where(trusted, l_actor, floor), disk)
    reached = (cv2.dilate(trusted.astype(np.uint8), disk) > 0).astype(np.float32)
    # smoothed over the pixels it reached only: the floor beyond them must not pull it down
    near = cv2.GaussianBlur(reached, (0, 0), radius / 2)
    local = cv2.GaussianBlur(brightest * reached, (0, 0), radius / 2) / np.maximum(near, 1e-6)
    # nor below the actor's skin's mean over the face's wider light: a lid under a frown's
    # shadow is not a highlight where it is as bright as the actor's cheeks. Where the
    # brightest nearby is known only in part, the two are mixed, so the bound has no edge.
    wide = smooth_within(np.stack([l_fixed_s, l_fixed_s], -1), trusted.astype(np.float32),
                         max(WIDE_SCALE * iod * scale, 1.0))[..., 0]
    envelope = np.maximum(wide, near * local + (1 - near) * wide)
    # the result's lightness is taken as its shading, over its skin: its grain is not what
    # is too bright, and the eye whites and teeth next to the skin do not count. The bound
    # is never below the actor's own lightness there, smoothed the same way: the result may
    # be as bright as the target wherever the target is, whatever is there.
    shading = max(SHADING_SCALE * iod * scale, 0.5)
    both = smooth_within(np.stack([l_result_s, l_fixed_s], -1), user_s, shading)
    excess = np.maximum(both[..., 0] - np.maximum(envelope, both[..., 1]), 0).astype(np.float32)
    if not excess.any():
        return result
    kept = np.float32(KNEE) * np.tanh(excess / np.float32(KNEE))
    # the weights end where a feature's hull does: the change fades there rather than stops
    change_s = np.float32(share) * cv2.GaussianBlur(user_s, (0, 0), shading) * (kept - excess)
    big = lambda x: cv2.resize(x, (w, h), interpolation=cv2.INTER_LINEAR)  # noqa: E731
    change = big(change_s)
    # a highlight is white light added to the skin: made darker it would be grey, so what is
    # taken away takes the pixel's colour with it towards that of the skin around it
    colour = result - l_result[..., None] * _BRIGHTER
    fair = user_s * np.exp(-excess / np.float32(KNEE))
    skin_colour = big(smooth_within(small(colour), fair, max(ENVELOPE_SCALE * iod * scale, 1.0)))
    towards = (1 - np.exp(change / np.float32(COLOUR_SCALE)))[..., None]
    return result + change[..., None] * _BRIGHTER + towards * (skin_colour - colour)
