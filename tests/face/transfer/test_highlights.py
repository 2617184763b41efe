"""The result's skin held to the brightness the actor's light gives (pure functions)."""

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.colorspace import perceptual_to_rgb8, to_perceptual
from streamreen_face.transfer.highlights import KNEE, bounded_brightness, lightness

IOD = 100.0
SIZE = 200
SKIN = (200, 150, 130)


def skin_picture(seed: int = 0) -> np.ndarray:
    """(SIZE, SIZE, 3) uint8: flat-lit skin with a little grain."""
    rng = np.random.default_rng(seed)
    picture = np.float32(SKIN) + rng.normal(0, 2, (SIZE, SIZE, 3)).astype(np.float32)
    return np.clip(picture, 0, 255).astype(np.uint8)


def disk(radius: int, centre: tuple[int, int] = (SIZE // 2, SIZE // 2)) -> np.ndarray:
    mask = np.zeros((SIZE, SIZE), np.uint8)
    cv2.circle(mask, centre, radius, 1, -1)
    return mask.astype(bool)


def everywhere() -> np.ndarray:
    return np.ones((SIZE, SIZE), np.float32)


def test_a_result_no_brighter_than_the_actors_skin_is_left_as_it_is():
    actor = skin_picture(0)
    darker = (skin_picture(1).astype(np.float32) * 0.8).astype(np.uint8)
    result = to_perceptual(darker)
    out = bounded_brightness(result, to_perceptual(actor), everywhere(), everywhere(), IOD)
    np.testing.assert_array_equal(out, result)


def test_a_lit_patch_is_brought_down_to_the_actors_light_and_nothing_else_moves():
    """A cheek 50% brighter than any of the actor's skin (a dim user's lit cheek top,
    brightened by the membrane) ends within KNEE of the actor's brightest; far from it the
    result is unchanged."""
    actor = skin_picture(0)
    patch = disk(25)
    lit = skin_picture(1).astype(np.float32)
    lit[patch] *= 1.5
    result = to_perceptual(np.clip(lit, 0, 255).astype(np.uint8))
    out = bounded_brightness(result, to_perceptual(actor), everywhere(), everywhere(), IOD)
    brightest = float(lightness(to_perceptual(actor)).max())
    centre = disk(10)
    assert float(lightness(result)[centre].mean()) > brightest + 0.3
    assert float(lightness(out)[centre].mean()) < brightest + KNEE + 0.01
    far = ~disk(60)
    np.testing.assert_array_equal(out[far], result[far])


def test_a_white_highlight_takes_the_colour_of_the_skin_around_it():
    """A window's highlight down a nose is white: made darker it would be grey. It comes out
    with the skin's hue (red over blue as the skin's, within a fifth)."""
    actor = skin_picture(0)
    stripe = np.zeros((SIZE, SIZE), bool)
    stripe[40:160, 92:108] = True
    picture = skin_picture(1)
    picture[stripe] = 250
    out = perceptual_to_rgb8(bounded_brightness(to_perceptual(picture), to_perceptual(actor), everywhere(), everywhere(), IOD))
    core = np.zeros_like(stripe)
    core[60:140, 96:104] = True
    red, blue = out[core][:, 0].astype(float).mean(), out[core][:, 2].astype(float).mean()
    assert red / blue == pytest.approx(SKIN[0] / SKIN[2], rel=0.2)
    assert red < 240


def test_what_the_weights_leave_out_is_kept():
    """An eye white, off the user's skin weights by more than their smoothing, is as bright
    as it was."""
    actor = skin_picture(0)
    picture = skin_picture(1)
    white = disk(15)
    picture[white] = 245
    user = np.ones((SIZE, SIZE), np.float32)
    user[disk(30)] = 0
    result = to_perceptual(picture)
    out = bounded_brightness(result, to_perceptual(actor), user, everywhere(), IOD)
    np.testing.assert_allclose(out[white], result[white], atol=1e-4)


def test_share_zero_and_no_actor_skin_leave_the_result_alone():
    actor, picture = skin_picture(0), skin_picture(1)
    picture[disk(25)] = 250
    result = to_perceptual(picture)
    assert bounded_brightness(result, to_perceptual(actor), everywhere(), everywhere(), IOD, share=0) is result
    nothing = np.zeros((SIZE, SIZE), np.float32)
    assert bounded_brightness(result, to_perceptual(actor), everywhere(), nothing, IOD) is result


def test_skin_as_bright_as_the_actors_around_a_shadow_it_cannot_trust_is_left_alone():
    """The actor's eye region under a frown is shadowed and not skin by colour: the user's
    lid there, as bright as the actor's cheeks, is no highlight. Neither the edge of what
    the actor's skin reaches nor the shadow itself darkens it (a first version darkened
    such a lid by up to 1.2 in ln lightness, in a patch with hard edges)."""
    actor = skin_picture(0)
    shadow = disk(40)
    actor[shadow] = (actor[shadow] * 0.6).astype(np.uint8)
    trusted = np.where(shadow, 0, 1).astype(np.float32)
    result = to_perceptual(skin_picture(1))
    out = bounded_brightness(result, to_perceptual(actor), everywhere(), trusted, IOD)
    assert np.abs(lightness(out) - lightness(result)).max() < 0.02
