"""The whole per-frame face transfer of paper 6.1 as one pure function: shape transfer,
piecewise-affine texture transfer with the in-between cross-dissolve, and the region the
user's face replaces; with the mouth's own source frames (``regions=split``) and the actor's
mouth interior (``mouth=actor``) blended in by the weights of :mod:`.mouth`."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import cv2
import numpy as np

from ..layout import INNER_LIPS, JAW, inter_ocular
from .masks import target_mask
from .glasses import find_rims
from .irises import follow_gaze
from .region import COLOURED_GROUPS, entering, eye_lines, lifted_brows, off_features, replaced_region, shading_weights, skin_likelihoods, socket_zone
from .lids import eye_closures, lash_factor, shut_lids
from .lips import PULL, closure, crease_factor, follow_actor, lip_gap, lip_texture, onto_lips, teeth_shown
from .lowpass import smooth_within
from .morph import lip_hold, morphed_mix
from .mouth import landmark_mouth_weights, mouth_interior, mouth_weight_map
from .shape_transfer import transfer_shape
from .warp import TriangleRaster, triangle_affines, triangulate, warp, with_ring

SEAMS = ("skin", "paper")
GLASSES = ("auto", "keep", "ignore")
LIPS = ("actor", "paper")
ALIGNS = ("flow", "landmarks")
RING_SCALES = {"skin": 1.6, "paper": 1.25}  # the skin seam may run up the forehead: the warp must reach it


@dataclass(frozen=True)
class Reference:
    """What the transfer needs of the user at rest, made once per source database.

    ``shape`` (68 + RING, 2) float32: the reference landmarks with their ring (of
    ``ring_scale``, see :func:`warp.with_ring`); ``triangles`` (K, 3) int32 over them; ``seam`` (H, W) uint8 in {0, 255}: the paper's seam
    mask on the reference frame (``seam="paper"``).
    """

    shape: np.ndarray
    triangles: np.ndarray
    seam: np.ndarray
    ring_scale: float = 1.25

    @cached_property
    def lipless(self) -> np.ndarray:
        """(K', 3) int32: Delaunay triangles over ``shape`` without the inner lips, which
        may join the upper lip to the lower across the teeth; ``lips="actor"`` warps the
        face through these and the mouth through :data:`.lips.LIP_TRIANGLES`."""
        return triangulate(self.shape, skip=INNER_LIPS)


def _face_box(actor: np.ndarray, user: np.ndarray, image_shape: tuple[int, int], pad: int = 2) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): both faces' outlines up to their foreheads, within the image."""
    points = np.vstack([actor[JAW], lifted_brows(actor, 0.6), user[JAW], lifted_brows(user, 0.6)])
    lo = np.floor(points.min(0)).astype(int) - pad
    hi = np.ceil(points.max(0)).astype(int) + pad + 1
    h, w = image_shape
    x0, y0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
    return x0, y0, max(min(int(hi[0]), w), x0), max(min(int(hi[1]), h), y0)


def transfer_face(image: np.ndarray, target: np.ndarray, actor: np.ndarray,
                  sources: list[tuple[np.ndarray, np.ndarray, float]], reference: Reference,
                  w_nr: float, seam: str = "skin", *, mouth_sources: list[tuple[np.ndarray, np.ndarray, float]] | None = None,
                  mouth_actor: bool = False, seam_iod: float = 0.0, glasses: str = "auto",
                  rims_before: float | None = None, lips: str = "paper", teeth_of: list[float] | None = None,
                  eyelids: str = "paper", irises: str = "paper", align: str = "landmarks") -> tuple[np.ndarray, dict[str, Any]] | None:
    """The user's face carried onto one target frame.

    ``image`` (H, W, 3) uint8 RGB: the target frame; ``target`` (68, 2) float32: the
    smoothed target shape; ``actor`` (68, 2): the actor's landmarks on this frame;
    ``sources``: (landmarks (68, 2), image (h, w, 3) uint8, beta) of the selected source
    frames, betas summing to 1; ``mouth_sources`` the same for the mouth when it has its own
    selections (the same betas, in the same order), blended with ``sources`` by the mouth
    weight, per landmark in the shape and per pixel in the texture. ``seam="skin"`` replaces
    the region of :func:`region.replaced_region` (every feature of both faces, bounded in
    skin); ``"paper"`` the user's feature mask at rest carried by the warp and intersected
    with the actor's (paper 6.2). ``mouth_actor``: the actor's mouth interior is to be laid
    over the composite inside the reenacted inner lips (transfer ``interior``, see
    :func:`.mouth.lay_interior`). ``seam_iod`` > 0: the skin seam, skin likelihoods and
    shading weights are found on the box scaled so that the actor's eyes are at most that
    many pixels apart, then scaled back (their cost falls with the square of the scale).
    ``glasses`` (seam="skin"): ``"auto"`` keeps the actor's glasses rims (:mod:`.glasses`) on
    top of the new face where the track's running rim evidence, ``rims_before`` on the
    frames before (None: the first), reaches ``WEARS_GLASSES``; ``"keep"`` keeps whatever
    rims are found on every frame; ``"ignore"`` looks for none. ``lips="actor"``: the
    reenacted inner lips take the actor's gap, closing where the actor's close
    (:mod:`.lips`); ``"paper"``: the shape transfer's. ``teeth_of``: :func:`.lips.teeth_shown`
    of each mouth source (of ``mouth_sources``, else ``sources``), if known.
    ``eyelids="actor"``: the reenacted eyes shut where the actor's shut, with the actor's
    lash line (:mod:`.lids`); ``"paper"``: the shape transfer's lids. ``irises="actor"``: the
    user's irises are moved along each eye to where the actor's look (:mod:`.irises`).
    ``align="flow"``: the source pictures are mixed as a morph, each moved onto the layout
    their betas average to (:mod:`.morph`); ``"landmarks"``: mixed as warped (paper).
    Returns (reenacted landmarks (68, 2) float32, transfer)
    with transfer ``box`` (x0, y0, x1, y1), ``image`` (y1 - y0, x1 - x0, 3) uint8 the
    cross-dissolved warped source, ``seam`` (same size) uint8 in {0, 1} and, with
    ``mouth_actor``, ``interior`` (alpha (same size) float32, the actor's picture warped onto
    the reenacted shape (same size, 3) uint8), and with the skin seam ``rims`` (the running
    rim evidence, float, or None) and ``kept`` ((same size) bool: the glasses rims that stay
    on top, or None); or None where the face leaves nothing to warp.
    """
    for name, value, choices in (("seam", seam, SEAMS), ("glasses", glasses, GLASSES), ("lips", lips, LIPS),
                                 ("eyelids", eyelids, LIPS), ("irises", irises, LIPS), ("align", align, ALIGNS)):
        if value not in choices:
            raise ValueError(f"{name} must be one of {', '.join(choices)}, found {value!r}")
    image_shape = image.shape[:2]
    reenacted = transfer_shape(target, [(pts, b) for pts, _, b in sources], w_nr)
    if mouth_sources is not None:
        w = landmark_mouth_weights(target)[:, None]
        reenacted = ((1 - w) * reenacted + w * transfer_shape(target, [(pts, b) for pts, _, b in mouth_sources], w_nr)).astype(np.float32)
    shut = teeth = 0.0
    if lips == "actor":
        shown = teeth_of if teeth_of is not None else [teeth_shown(picture, pts) for pts, picture, _ in mouth_sources or sources]
        shut, teeth = closure(target), float(sum(b * t for (_, _, b), t in zip(mouth_sources or sources, shown)))
        reenacted = follow_actor(reenacted, target, teeth)
    closures = eye_closures(target) if eyelids == "actor" else (0.0, 0.0)
    if max(closures) > 0:
        reenacted = shut_lids(reenacted, closures)
    dst = with_ring(reenacted, reference.ring_scale)
    triangles = reference.lipless if lips == "actor" else reference.triangles
    if seam == "paper":
        # the seam never leaves the actor's feature mask: warp only there (and one pixel
        # around it, which the Poisson guidance reads)
        inside_actor, clip = target_mask(actor, image_shape, pad=1)
        if not inside_actor.any():
            return None
        within = cv2.dilate(inside_actor, np.ones((3, 3), np.uint8)) > 0
    else:
        clip, within = _face_box(actor, reenacted, image_shape), None
    raster = TriangleRaster(dst, triangles, image_shape, clip=clip, within=within)
    if not raster.inside.any():
        return None

    def warped(pts: np.ndarray, picture: np.ndarray) -> np.ndarray:
        return warp(picture, raster, triangle_affines(dst, with_ring(pts, reference.ring_scale), triangles)).astype(np.float32)

    pictures = []
    for (pts, picture, b), (m_pts, m_picture, _) in zip(sources, mouth_sources or sources):
        eyes = warped(pts, picture)
        if m_picture is picture and np.array_equal(m_pts, pts):
            pictures.append(eyes)
        else:
            weight = mouth_weight_map(reenacted, raster.box)[..., None]
            pictures.append((1 - weight) * eyes + weight * warped(m_pts, m_picture))
    betas = [b for _, _, b in sources]
    if align == "flow" and len(pictures) > 1:  # one picture: nothing to line up, no hold to draw
        texture = morphed_mix(pictures, betas, raster.inside, lip_hold(reenacted, raster.box), float(inter_ocular(reenacted)))
    else:
        texture = sum(b * p for b, p in zip(betas, pictures))
    if lips == "actor":
        mouths = []
        for (pts, picture, b), t in zip(mouth_sources or sources, shown):
            gap = lip_gap(reenacted) * float(inter_ocular(pts)) / max(float(inter_ocular(reenacted)), 1e-9)
            mouths.append((onto_lips(pts, gap, PULL * t), picture, b))
        (lx0, ly0, lx1, ly1), lip_part, reach = lip_texture(mouths, reenacted, raster.box, image_shape)
        x0, y0 = raster.box[:2]
        region = texture[ly0 - y0 : ly1 - y0, lx0 - x0 : lx1 - x0]
        reach &= raster.inside[ly0 - y0 : ly1 - y0, lx0 - x0 : lx1 - x0]
        region[reach] = lip_part[reach]
        if shut * teeth > 0:
            _, actor_lips, actor_reach = lip_texture([(actor, image, 1.0)], reenacted, raster.box, image_shape)
            crease = crease_factor(actor_lips, actor_reach & reach, reenacted - np.float32([lx0, ly0]), shut * teeth)
            if crease is not None:
                region *= crease[..., None]
    actor_picture = warped(actor, image) if mouth_actor or max(closures) > 0 else None  # warped once for both uses
    if max(closures) > 0:
        lashes = lash_factor(actor_picture, raster.inside, reenacted - np.float32(raster.box[:2]), closures)
        if lashes is not None:
            texture *= lashes[..., None]
    if irises == "actor":
        x0, y0, x1, y1 = raster.box
        origin = np.float32([x0, y0])
        texture, _ = follow_gaze(texture, reenacted - origin, image[y0:y1, x0:x1], actor - origin, closures)
    texture = np.clip(texture + 0.5, 0, 255).astype(np.uint8)
    inside = cv2.erode(raster.inside.astype(np.uint8), np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    x0, y0, x1, y1 = raster.box
    if seam == "paper":
        mask = warp(reference.seam, raster, triangle_affines(dst, reference.shape, triangles), cv2.INTER_NEAREST) > 127
        transfer = {"box": raster.box, "image": texture, "seam": (mask & inside).astype(np.uint8)}
    else:
        origin = np.array([x0, y0], np.float32)
        crop, user, actor_box = image[y0:y1, x0:x1], reenacted - origin, actor - origin
        iod = float(inter_ocular(actor))
        rims = (glasses, rims_before)
        mask, skin, shade, (evidence, kept) = _skin_seam(crop, texture, inside, actor_box, user,
                                                         min(1.0, seam_iod / iod) if seam_iod > 0 else 1.0, rims)
        zone = socket_zone(user, mask.shape)
        texture = _hair_filled(texture, mask, skin[0], user, kept, zone, shade[2])
        transfer = {"box": raster.box, "image": texture, "seam": mask.astype(np.uint8), "skin": skin,
                    "shade": shade[:2], "lit": shade[3:], "scale": iod, "rims": evidence, "kept": kept,
                    "sockets": (zone, shade[2]),
                    "eye_lines": eye_lines(cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY), actor_box)}
    if mouth_actor:
        alpha = mouth_interior(reenacted, raster.box) * raster.inside
        transfer["interior"] = (alpha, np.clip(actor_picture + 0.5, 0, 255).astype(np.uint8))
    return reenacted, transfer


def _hair_filled(texture: np.ndarray, region: np.ndarray, skin: np.ndarray, points: np.ndarray,
                 kept: np.ndarray | None = None, zone: np.ndarray | None = None, outside: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) uint8: the warped user's ``texture`` with what enters the ``region`` (h, w)
    bool from its edge and is not her face (:func:`.region.entering`: the soft edge of her
    hair over a temple) taken from her skin around it (``skin`` (h, w) float32, a low-pass
    of 0.08 of the inter-ocular distance of ``points`` (68, 2)), so that the face reaches
    the region's edge; the fill fades out over 0.02 of that distance beyond it, so that
    its edge does not show. ``kept`` (h, w) bool or None: the actor's glasses rims cut out
    of the region; ``zone`` and ``outside``: the sockets and the pixels off the features,
    as :func:`.region.entering` takes them."""
    stray = entering(region.astype(np.uint8), skin, points, kept=kept, zone=zone, outside=outside)
    if not stray.any():
        return texture
    iod = float(inter_ocular(points))
    alpha = np.minimum(2 * cv2.GaussianBlur(stray.astype(np.float32), (0, 0), max(0.02 * iod, 0.5)), 1.0)
    reached = alpha > 1 / 255
    trusted = skin * ((skin >= 0.5) & region & ~stray)
    fill = smooth_within(texture.astype(np.float32), trusted, max(0.08 * iod, 1.0), at=reached)
    a = alpha[reached][:, None]
    filled = texture.copy()
    filled[reached] = np.clip(a * fill + (1 - a) * texture[reached] + 0.5, 0, 255).astype(np.uint8)
    return filled


def _skin_seam(crop: np.ndarray, texture: np.ndarray, inside: np.ndarray, actor: np.ndarray, user: np.ndarray,
               scale: float, rims: tuple[str, float | None] = ("ignore", None)
               ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], tuple[np.ndarray, ...],
                          tuple[float | None, np.ndarray | None]]:
    """The skin seam's region (h, w) bool, the skin likelihoods (user's, actor's), the
    shading weights (user's, actor's), (h, w) float32 each, the user's pixels off the
    features where the warp reached ((h, w) uint8, :func:`.region.off_features`, found at
    full size), the user's pixels off the features that are not skin, up to their hulls (the
    nose counted, and a lit lid: a highlight is white whatever the skin's colour) and the actor's skin by colour off
    them, and (rim evidence, the rims
    kept (h, w) bool or None) over the box: the actor's ``crop`` and the warped user's ``texture`` (h, w, 3)
    uint8, ``inside`` (h, w) bool where the warp reached, and the (68, 2) ``actor`` and
    ``user`` landmarks in box coordinates; ``rims`` the ``glasses`` mode and the evidence
    before (see :func:`transfer_face`); found on the box scaled by ``scale`` (at most 1)
    and scaled back."""
    h, w = crop.shape[:2]
    size = (max(8, round(w * scale)), max(8, round(h * scale)))
    if scale < 1 and (size[0] < w or size[1] < h):
        fx, fy = size[0] / w, size[1] / h
        to_small = lambda pts: ((pts + 0.5) * np.float32([fx, fy]) - 0.5).astype(np.float32)  # noqa: E731
        small = lambda im: cv2.resize(im, size, interpolation=cv2.INTER_AREA)  # noqa: E731
        mask, skin, shade, (evidence, kept) = _skin_seam(small(crop), small(texture), small(inside.astype(np.uint8)) > 0,
                                                         to_small(actor), to_small(user), 1.0, rims)
        big = lambda x: cv2.resize(x.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)  # noqa: E731
        return ((big(mask) > 0.5) & inside, (big(skin[0]), big(skin[1])),
                (big(shade[0]) * inside, big(shade[1]), off_features(user, (h, w)) * inside, big(shade[3]) * inside,
                 big(shade[4])),
                (evidence, None if kept is None else (big(kept) > 0.5) & ~((big(mask) > 0.5) & inside)))
    (user_skin, user_chroma), (actor_skin, actor_chroma) = (skin_likelihoods(texture, user, (3.0, 0.0)),
                                                            skin_likelihoods(crop, actor, (3.0, 0.0)))
    skin = (user_skin, actor_skin)
    mask = replaced_region(crop, texture, inside, actor, user, skin=skin) > 0
    mode, before = rims
    evidence, kept = None, None
    if mode != "ignore":
        evidence, found = find_rims(cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY), actor_skin, actor, before, keep=mode == "keep")
        if found is not None:
            kept = found & mask
            mask &= ~kept
    user_off = off_features(user, inside.shape) * inside
    shade = (shading_weights(texture, user, user_chroma, user_off), shading_weights(crop, actor, actor_chroma), user_off,
             (off_features(user, inside.shape, COLOURED_GROUPS, grow=0.0) * inside).astype(np.float32),
             shading_weights(crop, actor, actor_chroma, off_features(actor, inside.shape, COLOURED_GROUPS)))
    return mask, skin, shade, (evidence, kept)
