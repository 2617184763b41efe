"""Compositing the warped user's face into the target frame (paper 6.2): Poisson blending
in the perception-based colour space of Chong et al. 2008 (or RGB) and a feathered seam, or
(``blend="multiband"``) a colour-statistics transfer and a Laplacian-pyramid blend."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from .colorspace import perceptual_to_rgb8, to_perceptual
from .highlights import bounded_brightness
from .lowpass import smooth_within
from .multiband import inward_masks, laplacian_blend, match_statistics, pyramid_levels, within_spread
from .poisson import blend_box, solve_box


SOCKET_SCALE = 0.08  # inter-ocular distances: the low-pass of the eye sockets' shading (a ring under an eye is about 0.1 tall)
DETAIL_SIGMAS = (0.0, 1.0, 2.0, 4.0)  # px: the Gaussians whose differences are the detail bands matched (grain, pores, edges)
DETAIL_GAIN = 2.0  # the most the user's own detail in a band is amplified (more would bring out its video's compression)
DETAIL_FIRST_GAINED = 1  # the finest band of a compressed video is its noise and blocks: only the coarser ones are amplified
DETAIL_THRESHOLD = 1.5  # the user's skin's spread in a band under which its detail is not amplified (from 1 to 2 of it, partly)
DETAIL_GRAIN_BANDS = 2  # the finest bands whose remaining shortfall the actor's own detail makes up
DETAIL_CLIP = 2.0  # the actor's detail is soft-clipped at this many of its spreads: a mole or a crease stands out of a grain
MIN_MEASURED = 200  # px of clear skin on each side below which the detail is left as it is


def _feathered(seam: np.ndarray, feather: float, inward: bool) -> np.ndarray:
    """(h, w) float32 alpha of a bool seam: blurred by a separable Gaussian of ``feather``
    px cut at 3 sigma (OpenCV's GaussianBlur takes 4); ``inward``: zero on and outside the
    seam's boundary, rising inside it."""
    alpha = seam.astype(np.float32)
    if feather > 0:
        kernel = cv2.getGaussianKernel(2 * int(np.ceil(3 * feather)) + 1, feather, cv2.CV_32F)
        alpha = cv2.sepFilter2D(alpha, -1, kernel, kernel, borderType=cv2.BORDER_CONSTANT)
        if inward:
            alpha = np.clip(2 * alpha - 1, 0, 1) * seam
    return alpha


BLENDS = ("poisson", "multiband")


def composite(image: np.ndarray, transfer: dict[str, Any], feather: float = 9.0, color_space: str = "perceptual",
              shading: float = 0.5, weight: float = 1.0, blend: str = "poisson", sockets: float = 0.5,
              detail: float = 1.0, highlights: float = 1.0) -> np.ndarray:
    """The target ``image`` (H, W, 3) uint8 with the warped face of ``transfer`` blended in,
    its alpha times ``weight`` (0..1: a face fading in or out).

    ``blend="poisson"`` (paper 6.2): a Poisson solve in ``color_space``, then the seam's
    boundary blended with a Gaussian of ``feather`` px. ``"multiband"``
    (:mod:`.multiband`): the user's face moved to the actor's colour statistics over the
    seam (each face's pixels weighted by its skin likelihood where the transfer has one),
    then a Laplacian-pyramid blend whose finest mask is the seam feathered inward by
    ``feather`` px, the actor's non-skin inside the seam filled with its skin so that it
    cannot come back in the coarse bands; the result is handed over to that filled actor by
    the same mask and cut to the seam, so nothing outside the seam changes, except where the
    seam's edge crosses an occluder of the actor's (hair over a temple): there it is
    feathered inward to the actor's own pixels (:func:`_handed_over`).

    A transfer that carries ``kept`` ((h, w) bool over its box, outside its seam: the
    actor's glasses rims) has it cut out of the composite, the target showing there.

    A transfer that carries ``skin`` ((h, w) float32 skin likelihoods of the warped user and
    of the actor over its box) and ``scale`` (the actor's inter-ocular distance in px) is
    composited with two more steps: the user's coarse shading, a low-pass over the user's
    skin of ``shading`` inter-ocular distances, is exchanged for the actor's, so that the
    user's own shadows and highlights (dark sockets, a shiny nose) do not come along; and,
    for the Poisson solve, the boundary values are taken from the actor's skin only (pixels
    that are not skin, hair or glasses where the seam touches them, are filled from the skin
    around them), so that no dark feature enters the face as the membrane. The feather then
    runs inward only, so the filled values never show.

    A transfer that also carries ``sockets`` ((h, w) float32 each: the eye-socket zone of
    :func:`.region.socket_zone` and the user's pixels outside its feature hulls, whatever
    their colour) has the share ``sockets`` (0..1) of the user's finer shading inside that
    zone, a low-pass of SOCKET_SCALE inter-ocular distances over those pixels, exchanged
    for the actor's over the actor's skin, so that the user's dark sockets and rings do not
    come along whole.

    With ``skin`` in the perceptual space, the share ``highlights`` (0..1) of what the result's
    skin is brighter than the actor's skin around it allows is taken away softly
    (:func:`.highlights.bounded_brightness`): the user's lit cheek under a shaded eye, or a
    window's highlight down the nose, does not come out whiter than the actor's light gives.
    """
    if blend not in BLENDS:
        raise ValueError(f"blend must be one of {', '.join(BLENDS)}, found {blend!r}")
    x0, y0, x1, y1 = transfer["box"]
    # the result differs from the target only where the seam's guidance reaches, in the
    # seam's box; the feathered alpha is zero outside the seam, so outside that box the
    # target passes through untouched. The box may reach past the transfer's (to a length
    # the sine transform is fast on): the source is zero there, where no guidance reads it.
    sx, sy, sw, sh = cv2.boundingRect(transfer["seam"].astype(np.uint8, copy=False))
    by0, by1, bx0, bx1 = blend_box((sx + x0, sy + y0, sw, sh), image.shape[:2], margin=2)
    region = (slice(by0, by1), slice(bx0, bx1))
    inner = (slice(max(by0, y0) - by0, min(by1, y1) - by0), slice(max(bx0, x0) - bx0, min(bx1, x1) - bx0))
    within = (slice(max(by0, y0) - y0, min(by1, y1) - y0), slice(max(bx0, x0) - x0, min(bx1, x1) - x0))

    def boxed(picture: np.ndarray, dtype: type = np.float32) -> np.ndarray:
        out = np.zeros((by1 - by0, bx1 - bx0) + picture.shape[2:], dtype)
        out[inner] = picture[within]
        return out

    source = boxed(transfer["image"], np.uint8)
    seam = boxed(transfer["seam"] > 0, bool)
    # occluders the transfer keeps (the actor's glasses rims) are holes in its seam: the solve
    # and the pyramid run over the whole face, and the holes are cut out at the end, with an
    # edge of about a pixel, so that neither the membrane nor a feather carries them
    holes = boxed(transfer["kept"], bool) & ~seam if transfer.get("kept") is not None else None
    if holes is not None:
        seam |= holes
    # the transfer's image is known only inside its box: seam pixels on the box's edge would
    # read guidance from outside it, so the target keeps them (at the image's border they
    # lie on the solve's fixed ring anyway)
    seam[inner][[0, -1], :] = False
    seam[inner][:, [0, -1]] = False
    target = image[region]
    perceptual = color_space == "perceptual"
    guide = to_perceptual(source) if perceptual else source.astype(np.float32)
    fixed = to_perceptual(target) if perceptual else target.astype(np.float32)
    skin = transfer.get("skin")
    skin_actor = boxed(skin[1]) if skin is not None else None
    shade_user, shade_actor = (boxed(transfer["shade"][0]), boxed(transfer["shade"][1])) if skin is not None else (None, None)
    users, actors = (seam * boxed(skin[0]), seam * skin_actor) if skin is not None else (seam.astype(np.float32),) * 2
    if blend == "multiband" and users.sum() > 0 and actors.sum() > 0:
        guide, (mean, std) = match_statistics(guide, users, fixed, actors)
        if skin is not None:
            # what the skin likelihood lets through but lies far from the face's skin
            # colour (a dark brow, lashes) is not skin either
            actor_like, user_like = within_spread(fixed, mean, std), within_spread(guide, mean, std)
            actor_like &= skin_actor >= 0.1
            skin_actor, shade_actor, shade_user = skin_actor * actor_like, shade_actor * actor_like, shade_user * user_like
    if skin is not None and shading > 0:
        guide = exchanged_shading(guide, fixed, shade_user, shade_actor, shading * float(transfer["scale"]))
    if skin is not None and sockets > 0 and transfer.get("sockets") is not None:
        zone, user_pixels = (boxed(x) for x in transfer["sockets"])
        # the user's side counts every pixel off the features: a shadowed socket is not
        # skin-coloured, and it is what must go
        guide = exchanged_shading(guide, fixed, user_pixels, shade_actor * skin_actor, SOCKET_SCALE * float(transfer["scale"]),
                                  min(sockets, 1.0) * zone)
    if skin is not None and detail > 0:
        guide = matched_detail(guide, fixed, users * shade_user, actors * shade_actor, min(detail, 1.0))
    actor_picture = fixed
    if blend == "poisson":
        if skin is not None:
            # the membrane is the actor-minus-user difference on the ring just outside the
            # seam: in both pictures, what is not skin there (the actor's brow or glasses,
            # the user's hair) is filled from the skin around it, so that neither enters
            # the face (inside the seam the guide is left as it is)
            band = _inner_edge(seam)
            near = cv2.dilate(band.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
            skin_user = boxed(skin[0])
            fixed = _skin_filled(fixed, near & (skin_actor < 0.5), skin_actor * (skin_actor >= 0.5), float(transfer["scale"]))
            guide = _skin_filled(guide, near & ~seam & (skin_user < 0.5), skin_user * (skin_user >= 0.5), float(transfer["scale"]))
        solved_f = solve_box(guide, fixed, seam)
        alpha = _feathered(seam, feather, inward=skin is not None)
    else:
        # the actor's features inside the seam would come back in the pyramid's coarse bands
        # where the mask has not reached 1: the actor's side has them filled with its skin
        iod = float(transfer.get("scale", 100.0))
        under = _skin_filled(fixed, seam & (skin_actor == 0), skin_actor, iod) if skin is not None else fixed
        # and the user's side is the user's face carried on smoothly past the seam, so that
        # it has no edge there for the fine bands to bring in
        user = np.where(seam[..., None], guide, smooth_within(guide, seam.astype(np.float32), max(0.08 * iod, 1.0)))
        levels = pyramid_levels(seam.shape, 0.5 * iod)
        widths = [min(feather * 2 ** k, 0.5 * iod) for k in range(levels + 1)]
        solved_f = laplacian_blend(user, under, inward_masks(seam, widths), levels)
        alpha = seam.astype(np.float32)
        if skin is not None:
            occluders = boxed(occluders_outside(transfer["seam"] > 0, skin[1], feather), bool)
            alpha = _handed_over(alpha, skin_actor == 0, occluders, feather)
    if skin is not None and perceptual and highlights > 0:
        lit_user, lit_actor = ((seam * boxed(transfer["lit"][0]), boxed(transfer["lit"][1])) if transfer.get("lit") is not None
                               else (users * shade_user, skin_actor * shade_actor))
        solved_f = bounded_brightness(solved_f, actor_picture, lit_user, lit_actor,
                                      float(transfer["scale"]), min(highlights, 1.0))
    solved = perceptual_to_rgb8(solved_f) if perceptual else np.clip(solved_f + 0.5, 0, 255).astype(np.uint8)
    lines = boxed(transfer["eye_lines"], bool) & seam if transfer.get("eye_lines") is not None else None
    if lines is not None and lines.any():
        # the actor's lashes and eyeliner wings inside the seam are replaced whole, not
        # feathered: where the seam passes close to an eye's outer corner the feather would
        # let half a wing through; they fade in over the seam's last 4 px only
        grown_lines = cv2.dilate(lines.astype(np.float32), np.ones((5, 5), np.uint8))
        edge = np.clip(cv2.distanceTransform(seam.astype(np.uint8), cv2.DIST_L2, 3) / 4.0, 0, 1)
        alpha = np.maximum(alpha, cv2.GaussianBlur(grown_lines, (0, 0), 1.5) * edge)
    if holes is not None:
        alpha *= _feathered(~(holes & seam), 1.0, inward=True)
    if weight < 1:
        alpha *= weight
    mixed = cv2.blendLinear(solved, target, alpha, 1 - alpha)
    result = image.copy()
    result[region] = mixed
    return result


def _inner_edge(seam: np.ndarray) -> np.ndarray:
    """(h, w) bool: the pixels of ``seam`` (h, w) bool with a neighbour (of 8) outside it."""
    return seam & ~(cv2.erode(seam.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)


def _handed_over(alpha: np.ndarray, not_skin: np.ndarray, occluders: np.ndarray, feather: float) -> np.ndarray:
    """(h, w) float32: the seam's hard ``alpha`` (h, w) float32 feathered inward over
    ``feather`` px where the seam's edge crosses an occluder of the actor's: something that is
    not skin on the edge (``not_skin`` (h, w) bool, as the multiband blend's actor side counts
    it) next to ``occluders`` (h, w) bool, the actor's non-skin outside the seam (hair over a
    temple; see :func:`occluders_outside`). Inside the seam the blend has it filled with skin,
    and a hard cut would show the fill as a straight pale edge against it. Elsewhere (the
    actor's skin, or a raised brow's tip or an eyeliner wing that crosses the edge) the cut
    stays hard, so that none of them comes back inside."""
    seam = alpha > 0
    edge = _inner_edge(seam)
    crossing = edge & not_skin & (cv2.dilate(occluders.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    if feather <= 0 or not crossing.any():
        return alpha
    near = cv2.distanceTransform((~crossing).astype(np.uint8), cv2.DIST_L2, 3)
    share = np.clip(1 - near / feather, 0, 1).astype(np.float32)
    return alpha + share * (_feathered(seam, feather, inward=True) - alpha)


def occluders_outside(seam: np.ndarray, skin: np.ndarray, thickness: float) -> np.ndarray:
    """(h, w) bool: the pixels outside ``seam`` (h, w) bool whose actor skin likelihood
    ``skin`` (h, w) float32 is under one half, in patches at least ``thickness`` px across
    (an opening by a disc): hair or a hand, not a brow's tip or a lash that passes the seam."""
    reach = 2 * int(np.ceil(thickness / 2)) + 1
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (reach, reach))
    return cv2.morphologyEx(((skin < 0.5) & ~seam).astype(np.uint8), cv2.MORPH_OPEN, disc) > 0


def exchanged_shading(guide: np.ndarray, fixed: np.ndarray, user: np.ndarray, actor: np.ndarray, sigma: float,
                      zone: np.ndarray | None = None) -> np.ndarray:
    """(h, w, C) float32: the user's ``guide`` (h, w, C) with its low-pass of ``sigma`` px over
    the pixels ``user`` (h, w) float32 trusts taken away and the actor's ``fixed`` low-pass
    over ``actor`` put in its place, times ``zone`` (h, w) float32 in [0, 1] where given."""
    change = smooth_within(fixed, actor, max(sigma, 1.0)) - smooth_within(guide, user, max(sigma, 1.0))
    return guide + (change if zone is None else zone[..., None] * change)


def detail_bands(x: np.ndarray, count: int = len(DETAIL_SIGMAS) - 1) -> list[np.ndarray]:
    """The first ``count`` (h, w, C) float32 differences of ``x`` (h, w, C) blurred by
    successive Gaussians of DETAIL_SIGMAS px (the first unblurred): its finest detail first."""
    blurred, bands = x, []
    for before, sigma in list(zip(DETAIL_SIGMAS[:-1], DETAIL_SIGMAS[1:]))[:count]:
        wider = cv2.GaussianBlur(blurred, (0, 0), float(np.sqrt(sigma ** 2 - before ** 2)), borderType=cv2.BORDER_REFLECT)
        bands.append(blurred - wider)
        blurred = wider
    return bands


def detail_energy(detail: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(C,) float32: the mean square of ``detail`` (h, w, C) weighted by ``weights`` (h, w),
    over every other row and column (a statistic: a quarter of the pixels tell it)."""
    detail, weights = detail[::2, ::2], np.ascontiguousarray(weights[::2, ::2], np.float32)
    flat = (detail * detail).reshape(-1, detail.shape[-1])
    return (weights.reshape(1, -1) @ flat)[0] / max(float(weights.sum()), 1e-6)


def matched_detail(guide: np.ndarray, fixed: np.ndarray, user: np.ndarray, actor: np.ndarray, share: float = 1.0) -> np.ndarray:
    """(h, w, C) float32: the user's ``guide`` (h, w, C) given the fine detail of the actor's
    ``fixed`` (h, w, C) picture.

    A face from a softer or more compressed video than the actor's reads as waxy beside the
    actor's neck and ears. For each band of :func:`detail_bands`, the energy over the user's
    skin (``user`` (h, w) float32 weights) is compared with the actor's over the actor's skin
    (``actor``), each where its skin is clear of anything else by three of the widest band's
    sigma (a feature's edge has a halo in every band). A user sharper than the actor is left
    as it is (blind reviewers preferred the crisper face to one softened to the plate).
    Where it has less, the coarser bands are amplified to the
    actor's (at most by DETAIL_GAIN) where they are edges, stronger than DETAIL_THRESHOLD of
    the user's skin's own spread, so that the user's eyes and lips get the actor's sharpness
    and its video's noise is left alone. What the finest bands still lack on the result is
    made up from the actor's own detail there (on its picture with what is not skin filled
    from the skin around it), soft-clipped at DETAIL_CLIP of its spread so that no mole or
    crease comes along whole, on the pixels both trust: the actor's camera grain and pores,
    moving with the actor's head as the rest of the frame does. ``share`` (0..1) scales all
    of it."""
    # a band's detail reaches past a feature's edge (a brow's halo): each side's energy is
    # measured on its skin away from anything else, and the actor's detail is taken from
    # its picture with what is not skin filled from the skin around it
    measured_user, measured_actor = _clear_skin(user), _clear_skin(actor)
    if measured_user.sum() < MIN_MEASURED or measured_actor.sum() < MIN_MEASURED:
        return guide
    actor_bands = detail_bands(_skin_only(fixed, actor))
    e_actor = [detail_energy(d, measured_actor) for d in actor_bands]
    out = guide.copy()
    user_bands = detail_bands(guide)
    amplified = False
    for k, (d_user, e) in enumerate(zip(user_bands, e_actor)):
        # one gain for all channels, from their summed energy: a compressed video's colour is
        # blurred more than its lightness, and amplifying it alone would bring out its blocks
        # (a band that neither picture has is left alone)
        e_user = detail_energy(d_user, measured_user)
        gain = float(np.clip(np.sqrt((e.sum() + 1e-4) / (e_user.sum() + 1e-4)), 1, DETAIL_GAIN))
        if gain > 1 and k >= DETAIL_FIRST_GAINED:
            # as an unsharp mask's threshold: what is no stronger than the user's skin's own
            # detail there (its video's noise and blocks) is not amplified, only edges are
            floor = np.float32(DETAIL_THRESHOLD) * np.sqrt(e_user).astype(np.float32)
            edge = np.clip(np.abs(d_user) / np.maximum(floor, 1e-6) - 1, 0, 1)
            out += np.float32(share * (gain - 1)) * d_user * (edge * edge * (3 - 2 * edge))
            amplified = True
    # the bands overlap, so what the finest still lack is measured on the result (the user's
    # own bands where nothing was amplified)
    result_bands = detail_bands(out, DETAIL_GRAIN_BANDS) if amplified else user_bands[:DETAIL_GRAIN_BANDS]
    grain = np.zeros_like(guide)
    for d_out, d_actor, e in zip(result_bands, actor_bands, e_actor):
        missing = np.clip(1 - detail_energy(d_out, measured_user) / np.maximum(e, 1e-9), 0, 1)
        limit = (DETAIL_CLIP * np.sqrt(e)).astype(np.float32)
        grain += np.sqrt(share * missing).astype(np.float32) * limit * np.tanh(d_actor / np.maximum(limit, 1e-6))
    both = cv2.GaussianBlur(np.minimum(user, actor).astype(np.float32), (0, 0), 1.0)
    return out + both[..., None] * grain


def _clear_skin(weights: np.ndarray) -> np.ndarray:
    """(h, w) float32 in {0, 1}: where ``weights`` (h, w) are at least one half everywhere
    within 3 of the widest detail band's sigma."""
    reach = 2 * int(np.ceil(3 * DETAIL_SIGMAS[-1])) + 1
    return cv2.erode((weights >= 0.5).astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (reach, reach)),
                     borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(np.float32)


def _skin_only(picture: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(h, w, C) float32: ``picture`` (h, w, C) with the pixels whose ``weights`` (h, w) are
    under one half filled from those around them: a normalized convolution over the widest
    detail band's sigma, worked out at half size (the fill has no detail to keep)."""
    keep = weights >= 0.5
    if keep.all() or not keep.any():
        return picture
    h, w = keep.shape
    half = (max(1, w // 2), max(1, h // 2))
    trust = cv2.resize((weights * keep).astype(np.float32), half, interpolation=cv2.INTER_AREA)
    sums = cv2.resize(picture * (weights * keep)[..., None], half, interpolation=cv2.INTER_AREA).reshape(half[1], half[0], -1)
    sigma = DETAIL_SIGMAS[-1] / 2
    fill = cv2.GaussianBlur(sums, (0, 0), sigma).reshape(sums.shape) / np.maximum(cv2.GaussianBlur(trust, (0, 0), sigma), 1e-3)[..., None]
    fill = cv2.resize(fill, (w, h), interpolation=cv2.INTER_LINEAR).reshape(picture.shape)
    return np.where(keep[..., None], picture, fill)


def _skin_filled(fixed: np.ndarray, fill: np.ndarray, skin: np.ndarray, iod: float) -> np.ndarray:
    """(h, w, C) float32: the actor's ``fixed`` (h, w, C) with the pixels of ``fill`` (h, w)
    bool taken from the pixels around them, each counted by ``skin`` (h, w) float32
    (normalized convolution over 0.08 inter-ocular distances ``iod``)."""
    if not fill.any():
        return fixed
    fixed = fixed.copy()
    fixed[fill] = smooth_within(fixed, skin, max(0.08 * iod, 1.0), at=fill)
    return fixed
