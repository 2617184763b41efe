"""The compositing's exact figures: the wide Gaussian against OpenCV's at full size, the
defaults against their written values, and the RGB path's rounding, which must give back
a frame blended into itself and a brighter copy of it to the level."""

import cv2
import numpy as np
import pytest

from streamreen_face.transfer.composite import composite
from streamreen_face.transfer.lowpass import gaussian_blur

from ..synthetic import portrait_seam


@pytest.mark.parametrize("sigma", [1.5, 6.0, 25.0])
@pytest.mark.parametrize("shape", [(90, 300), (260, 120)])  # wider and taller than high: the two axes scale apart
def test_the_wide_gaussian_is_opencvs_at_full_size_to_a_hundredth(shape, sigma):
    rng = np.random.default_rng(int(sigma * 10))
    x = cv2.GaussianBlur(rng.uniform(0, 1, shape + (3,)).astype(np.float32), (0, 0), 2)
    ramp = np.linspace(0, 1, shape[1], dtype=np.float32)[None, :, None] * np.linspace(1, 0, shape[0], dtype=np.float32)[:, None, None]
    x = x + ramp  # a slope to the edges, where the border rule shows
    exact = cv2.GaussianBlur(x, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
    assert np.abs(gaussian_blur(x, sigma) - exact).max() < 0.01 * float(x.max() - x.min())


def test_the_defaults_are_the_written_feather_and_the_perceptual_space():
    image, box, seam = portrait_seam()
    x0, y0, x1, y1 = box
    other = cv2.GaussianBlur(image, (0, 0), 4)[y0:y1, x0:x1] // 2 + 60  # a different face, so the settings show
    transfer = {"box": box, "image": other, "seam": seam}
    default = composite(image, transfer)
    assert np.array_equal(default, composite(image, transfer, 9.0, "perceptual", blend="poisson"))
    assert not np.array_equal(default, composite(image, transfer, 10.0, "perceptual"))
    assert not np.array_equal(default, composite(image, transfer, 9.0, "rgb"))
    with pytest.raises(ValueError, match="^blend must be one of poisson, multiband, found 'laplace'$"):
        composite(image, transfer, blend="laplace")


def test_in_rgb_a_frame_and_a_brighter_copy_come_back_to_the_level():
    image, box, seam = portrait_seam()
    x0, y0, x1, y1 = box
    itself = {"box": box, "image": image[y0:y1, x0:x1].copy(), "seam": seam}
    assert np.array_equal(composite(image, itself, 9.0, "rgb"), image)
    image = np.clip(image, 20, 255)
    darker = image - np.uint8(20)  # the user: the actor's picture, 20 levels darker, nothing clipped
    lifted = {"box": box, "image": darker[y0:y1, x0:x1].copy(), "seam": seam}
    assert np.array_equal(composite(image, lifted, 9.0, "rgb"), image)  # the gradients agree, the boundary lifts it back
