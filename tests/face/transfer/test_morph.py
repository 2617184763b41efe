"""The in-between dissolve as a morph (transfer/morph.py), on textured pictures whose one
dark spot (a nostril, say) sits a few pixels apart in each."""

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.morph import MAX_SHIFT, lip_hold, morphed_mix

from ..synthetic import portrait_landmarks

SIZE = 160
IOD = 100.0


def picture_with_spot(x: float, seed: int = 3) -> np.ndarray:
    """(SIZE, SIZE, 3) float32: a skin-like texture with a dark spot centred at (x, 80)."""
    rng = np.random.default_rng(seed)
    grain = cv2.GaussianBlur(rng.normal(0, 12, (SIZE, SIZE)).astype(np.float32), (0, 0), 2.0)
    picture = np.full((SIZE, SIZE), 170, np.float32) + grain
    yy, xx = np.mgrid[:SIZE, :SIZE]
    picture -= 110 * np.exp(-((xx - x) ** 2 + (yy - 80) ** 2) / (2 * 3.0**2))
    return np.repeat(picture[..., None], 3, axis=2)


def spot_centre(picture: np.ndarray) -> tuple[float, float]:
    """(x, darkness): where the row through the spot is darkest, and how far below the
    texture's level of 170 it falls there."""
    row = cv2.GaussianBlur(picture[..., 0], (0, 0), 1.0)[80, 20:140]
    return 20 + float(np.argmin(row)), 170 - float(row.min())


@pytest.fixture
def pair():
    """The spot at x = 76 in one picture and x = 84 in the other, the same grain in both
    (the grain moved with the spot would be a whole-picture shift, which the landmarks
    have already taken away)."""
    return [picture_with_spot(76), picture_with_spot(84)]


INSIDE = np.ones((SIZE, SIZE), bool)
NO_HOLD = np.zeros((SIZE, SIZE), np.float32)


def test_the_plain_mix_draws_the_spot_twice_and_the_morph_once(pair):
    _, whole = spot_centre(pair[0])
    _, plain_dark = spot_centre(0.5 * pair[0] + 0.5 * pair[1])
    x, dark = spot_centre(morphed_mix(pair, [0.5, 0.5], INSIDE, NO_HOLD, IOD))
    assert plain_dark < 0.6 * whole, "the plain mix's spot should be two faint halves"
    assert dark > 0.9 * whole, f"the morph's spot is {dark:.0f} below the texture against {whole:.0f}: not one whole spot"
    assert abs(x - 80) <= 1.5, f"the morph's spot is at {x}, not half-way"


@pytest.mark.parametrize("beta", [0.2, 0.8])
def test_the_spot_sits_where_the_weights_average_its_places(pair, beta):
    x, _ = spot_centre(morphed_mix(pair, [1 - beta, beta], INSIDE, NO_HOLD, IOD))
    assert abs(x - (76 + 8 * beta)) <= 1.5, f"the spot is at {x}, not {76 + 8 * beta}"


def test_the_layout_does_not_jump_when_the_largest_weight_changes_hands(pair):
    """Carrying every picture onto the one of largest weight jumps by the whole offset here;
    the morph's layout is the same either side of 0.5."""
    before = morphed_mix(pair, [0.51, 0.49], INSIDE, NO_HOLD, IOD)
    after = morphed_mix(pair, [0.49, 0.51], INSIDE, NO_HOLD, IOD)
    assert abs(spot_centre(before)[0] - spot_centre(after)[0]) <= 1.0
    assert np.abs(before - after).mean() < 1.0


def test_nothing_moves_where_held(pair):
    plain = 0.5 * pair[0] + 0.5 * pair[1]
    held = morphed_mix(pair, [0.5, 0.5], INSIDE, np.ones((SIZE, SIZE), np.float32), IOD)
    assert np.abs(held - plain).max() < 1e-3


def test_a_shift_past_the_bound_is_not_followed():
    """Spots 2 MAX_SHIFT apart (which the flow finds) are a mismatch the landmarks left:
    each picture moves by at most MAX_SHIFT, so they are not merged into one."""
    far = 2 * MAX_SHIFT * IOD
    pictures = [picture_with_spot(80 - far / 2), picture_with_spot(80 + far / 2)]
    out = morphed_mix(pictures, [0.5, 0.5], INSIDE, NO_HOLD, IOD)
    _, dark = spot_centre(out)
    assert dark < 0.75 * spot_centre(pictures[0])[1], "spots that far apart were merged"


def test_one_picture_and_the_outside_are_left_as_they_are(pair):
    assert np.array_equal(morphed_mix(pair[:1], [1.0], INSIDE, NO_HOLD, IOD), pair[0])
    inside = INSIDE.copy()
    inside[:, :30] = False
    pictures = [p * inside[..., None] for p in pair]
    assert not morphed_mix(pictures, [0.5, 0.5], inside, NO_HOLD, IOD)[:, :30].any()


def test_the_warps_edge_does_not_darken_where_the_pictures_move():
    """Two textures 4 px apart, cut at the same column: each moves 2 px, and where it
    moves in from past the cut it brings nothing; the mix is renormalised there."""
    rng = np.random.default_rng(5)
    wide = cv2.GaussianBlur(rng.normal(0, 30, (SIZE, SIZE + 8)).astype(np.float32), (0, 0), 2.5) + 150
    inside = INSIDE.copy()
    inside[:, :30] = False
    pictures = [np.repeat(wide[:, k : k + SIZE, None], 3, axis=2) * inside[..., None] for k in (0, 4)]
    out = morphed_mix(pictures, [0.5, 0.5], inside, NO_HOLD, IOD)
    edge, middle = out[:, 30:33].mean(), out[:, 60:100].mean()
    assert abs(edge - middle) < 1.5, f"the three columns at the cut average {edge:.1f} against {middle:.1f} inside"


def test_the_hold_covers_the_lips_and_not_the_eyes_or_nose():
    points = portrait_landmarks().astype(np.float32)
    hold = lip_hold(points, (0, 0, 512, 512))
    lips = np.round(points[48:68]).astype(int)
    assert hold[lips[:, 1], lips[:, 0]].min() > 0.99
    for k in (30, 33, 36, 39, 42, 45):  # the nose's tip and base, the eyes' corners
        x, y = np.round(points[k]).astype(int)
        assert hold[y, x] < 0.05, f"landmark {k} is held"
