"""The replaced region: where the user's face replaces the actor's.

The paper composites inside the user's feature hull, assuming that after shape transfer the
two faces' features coincide. On real pairs they do not (higher brows, eyeliner tails,
lashes), and whatever of the actor lies outside the seam stays in the picture, while the
dark features the seam crosses enter the face as the Poisson membrane. So the region here
holds every feature of both faces, and its boundary is chosen to run through skin in both
pictures:

1. the *core*: the convex hull of both faces' features (landmarks 17-67, the actor's and
   the reenacted user's), the brows lifted (dlib's brow fit sits low on raised brows), grown
   by a margin: it must be replaced;
2. the *limit*: both faces' outlines (jaw and a forehead above the brows), shrunk by a
   margin: the user's texture is valid there and the actor's hair and background lie out;
3. between the two, the boundary is the cheapest closed path around the face (dynamic
   programming over angle in polar coordinates around the nose), where a pixel costs its
   non-skin likelihood in the actor and the warped user (skin models taken from each face's
   own cheeks, forehead and chin) and the gradient of their difference (where it is smooth,
   the Poisson membrane absorbs it). This plays the role of the graph cut of Dale et al.
   2011 ("Video Face Replacement"), restricted to closed, star-shaped seams.

Everything here is in the coordinates of one box of the target frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..layout import INNER_LIPS, JAW, LEFT_BROW, LEFT_EYE, NOSE, OUTER_LIPS, RIGHT_BROW, RIGHT_EYE, inter_ocular

FEATURES = np.arange(17, 68)
BROWS = np.concatenate([RIGHT_BROW, LEFT_BROW])
NOSTRILS = np.arange(31, 36)
FEATURE_GROUPS = (RIGHT_BROW, LEFT_BROW, RIGHT_EYE, LEFT_EYE, NOSE, np.concatenate([OUTER_LIPS, INNER_LIPS]))
COLOURED_GROUPS = FEATURE_GROUPS[:4] + FEATURE_GROUPS[5:]  # the features that are not skin: the nose is
ANGLES = 128
STEPS = 24
OUTWARD = 0.5  # cost of the seam's whole way from core to limit: where all else is equal, nearer the features


def up_direction(points: np.ndarray) -> np.ndarray:
    """(2,) unit vector from the chin (8) towards the nose bridge (27) of (68, 2) landmarks."""
    v = points[27] - points[8]
    return (v / max(float(np.hypot(*v)), 1e-6)).astype(np.float32)


def lifted_brows(points: np.ndarray, lift: float) -> np.ndarray:
    """(10, 2): the brow landmarks moved up the face by ``lift`` inter-ocular distances."""
    return points[BROWS] + lift * float(inter_ocular(points)) * up_direction(points)


def polygon_mask(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: the convex hull of (N, 2) points."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(np.round(points).astype(np.int32)), 1)
    return mask


SKIN_SAMPLES = 4000  # pixels the skin model's medians are taken over, evenly spread


def grown(mask: np.ndarray, radius: float) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: ``mask`` (h, w) uint8 dilated by a disc of ``radius`` px (at
    least 1), through a distance transform, which costs the same at any radius."""
    if not mask.any():
        return mask
    far = cv2.distanceTransform((mask == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    return (far <= max(round(radius), 1)).astype(np.uint8)


def shrunk(mask: np.ndarray, radius: float) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: ``mask`` eroded by a disc of ``radius`` px (at least 1); the
    picture's border does not erode it."""
    inside = cv2.distanceTransform(np.pad((mask > 0).astype(np.uint8), 1, constant_values=1), cv2.DIST_L2, cv2.DIST_MASK_5)
    return (inside[1:-1, 1:-1] > max(round(radius), 1)).astype(np.uint8)


def core_mask(actor: np.ndarray, user: np.ndarray, shape: tuple[int, int], *, grow: float = 0.1, brow_lift: float = 0.2) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: every feature of both faces ((68, 2) landmarks each, box
    coordinates), the brows lifted by ``brow_lift`` and the hull grown by ``grow``
    inter-ocular distances."""
    points = np.vstack([actor[FEATURES], user[FEATURES], lifted_brows(actor, brow_lift), lifted_brows(user, brow_lift)])
    return grown(polygon_mask(points, shape), grow * float(inter_ocular(actor)))


def outline_mask(points: np.ndarray, shape: tuple[int, int], *, forehead: float = 0.45, shrink: float = 0.06) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: the face of (68, 2) landmarks, jaw to a forehead line
    ``forehead`` inter-ocular distances above the brows, shrunk by ``shrink`` of them."""
    mask = polygon_mask(np.vstack([points[JAW], lifted_brows(points, forehead)]), shape)
    return shrunk(mask, shrink * float(inter_ocular(points)))


def feature_mask(points: np.ndarray, shape: tuple[int, int], grow: float = 0.12, brow_lift: float = 0.0,
                 groups: tuple[np.ndarray, ...] = FEATURE_GROUPS) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: each feature of (68, 2) landmarks (``groups``: brows, eyes,
    nose, lips) as its own hull, grown by ``grow`` inter-ocular distances; each brow's hull
    also takes in its landmarks lifted by ``brow_lift`` of them (where the brow may really be)."""
    mask = np.zeros(shape, np.uint8)
    up = brow_lift * float(inter_ocular(points)) * up_direction(points)
    for group in groups:
        pts = points[group]
        if brow_lift > 0 and group[0] in BROWS:
            pts = np.vstack([pts, pts + up])
        mask |= polygon_mask(pts, shape)
    return grown(mask, grow * float(inter_ocular(points)))


def skin_likelihood(image: np.ndarray, points: np.ndarray, *, lightness: float = 3.0) -> np.ndarray:
    """(h, w) float32 in [0, 1]: how much each pixel of ``image`` (h, w, 3) uint8 RGB looks
    like the skin of the face at (68, 2) ``points``.

    The model is a per-channel robust Gaussian in CIE Lab (median and 1.4826 MAD) of the
    face's own skin: its outline minus every feature grown by 0.12 inter-ocular distances.
    Lightness gets ``lightness`` times its measured tolerance, since shading varies more on
    skin than its colour does (0: chroma alone).
    """
    return skin_likelihoods(image, points, (lightness,))[0]


def skin_likelihoods(image: np.ndarray, points: np.ndarray, lightness: tuple[float, ...]) -> list[np.ndarray]:
    """:func:`skin_likelihood` for each of ``lightness``, the model measured once."""
    h, w = image.shape[:2]
    sample = outline_mask(points, (h, w), forehead=0.35, shrink=0.08) & (1 - feature_mask(points, (h, w)))
    lab = cv2.cvtColor(image, cv2.COLOR_RGB2LAB).astype(np.float32)
    pixels = lab[sample > 0]
    if len(pixels) < 50:
        return [np.ones((h, w), np.float32) for _ in lightness]
    pixels = pixels[:: max(1, len(pixels) // SKIN_SAMPLES)]
    median = np.median(pixels, 0)
    spread = np.maximum(1.4826 * np.median(np.abs(pixels - median), 0), (4.0, 2.0, 2.0)).astype(np.float32)
    # in float32 throughout: the likelihoods are float32, and float64 work only costs more
    scaled = (lab - median.astype(np.float32)) / spread
    np.square(scaled, out=scaled)
    chroma = scaled[..., 1] + scaled[..., 2]
    likelihoods = []
    for tolerance in lightness:
        d2 = chroma + scaled[..., 0] / np.float32(tolerance * tolerance) if tolerance > 0 else chroma
        likelihoods.append(np.exp(d2 * np.float32(-1 / 18.0)))  # 3 sigma: 0.61; 6 sigma: 0.14
    return likelihoods


def off_features(points: np.ndarray, shape: tuple[int, int], groups: tuple[np.ndarray, ...] = FEATURE_GROUPS,
                 grow: float = 0.04) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: the pixels outside every feature's hull (of ``groups``) grown
    by ``grow`` inter-ocular distances (at least a pixel), of the face at (68, 2) ``points``."""
    return 1 - feature_mask(points, shape, grow=grow, groups=groups)


def shading_weights(image: np.ndarray, points: np.ndarray, chroma: np.ndarray | None = None,
                    outside: np.ndarray | None = None) -> np.ndarray:
    """(h, w) float32 in [0, 1]: the pixels whose low-pass is the face's coarse shading:
    skin by chroma (``chroma``: ``skin_likelihood(image, points, lightness=0)``, computed
    here when not given; a shadowed socket is still skin), outside every feature's hull
    (``outside``: :func:`off_features`, computed here when not given)."""
    if chroma is None:
        chroma = skin_likelihood(image, points, lightness=0)
    return chroma * (off_features(points, image.shape[:2]) if outside is None else outside)


def socket_zone(points: np.ndarray, shape: tuple[int, int], inner: float = 0.12, outer: float = 0.3) -> np.ndarray:
    """(h, w) float32 in [0, 1]: the eye sockets of the face at (68, 2) ``points``: 1 within
    ``inner`` inter-ocular distances of either eye's hull, fading linearly to 0 at ``outer``."""
    eyes = polygon_mask(points[RIGHT_EYE], shape) | polygon_mask(points[LEFT_EYE], shape)
    far = cv2.distanceTransform((eyes == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5) / float(inter_ocular(points))
    return np.clip((outer - far) / (outer - inner), 0, 1).astype(np.float32)


def eye_lines(grey: np.ndarray, points: np.ndarray, *, reach: float = 0.4, contrast: float = 20.0) -> np.ndarray:
    """(h, w) bool: the dark lines that grow out of the eyes of the face at (68, 2) ``points``
    in ``grey`` (h, w) uint8: lashes, eyeliner and its wings. A line is a pixel at least
    ``contrast`` grey levels darker than its surroundings within 0.08 inter-ocular distances
    (a morphological black-hat); those within ``reach`` of them of an eye's outer corner
    count when they join that eye (within 0.06 of its hull). Broad dark areas such as hair
    are not lines, and a line that does not join an eye (a strand, a crease) is left out.
    The eyes' own hulls are not in it."""
    h, w = grey.shape
    iod = float(inter_ocular(points))
    size = max(3, int(round(0.08 * iod)) | 1)
    ellipse = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    radius = int(reach * iod)
    found = np.zeros((h, w), bool)
    for eye, corner in ((RIGHT_EYE, 36), (LEFT_EYE, 45)):
        cx, cy = (int(v) for v in np.round(points[corner]))
        # only the disc around the corner is looked at: its box, with room for the black-hat
        x0, y0, x1, y1 = max(cx - radius - size, 0), max(cy - radius - size, 0), min(cx + radius + size + 1, w), min(cy + radius + size + 1, h)
        if x0 >= x1 or y0 >= y1:
            continue
        box = (slice(y0, y1), slice(x0, x1))
        lines = cv2.morphologyEx(np.ascontiguousarray(grey[box]), cv2.MORPH_BLACKHAT, ellipse) > contrast
        near = np.zeros(lines.shape, np.uint8)
        cv2.circle(near, (cx - x0, cy - y0), radius, 1, -1)
        hull = polygon_mask(points[eye] - np.float32([x0, y0]), lines.shape)
        count, labels = cv2.connectedComponents((lines & (near > 0)).astype(np.uint8), connectivity=8)
        joined = np.unique(labels[(grown(hull, 0.06 * iod) > 0) & (labels > 0)])
        found[box] |= np.isin(labels, joined[joined > 0]) & (hull == 0)
    return found


def _dark_features(points: np.ndarray, shape: tuple[int, int], eyes: float, brows: float, lips: float) -> np.ndarray:
    """(h, w) uint8: the features that are not skin-coloured (brows lifted 0.3 inter-ocular
    distances, eyes, lips, nostrils), each grown by its own share of them."""
    return _dark_feature_masks(points, shape, (eyes, brows, lips))[0]


def _dark_feature_masks(points: np.ndarray, shape: tuple[int, int], *growths: tuple[float, float, float]) -> list[np.ndarray]:
    """(h, w) uint8 masks, one per (eyes, brows, lips) of ``growths``: the features that are
    not skin-coloured (brows lifted 0.3 inter-ocular distances, eyes, lips, nostrils at half
    the eyes'), each grown by its own share of them. Each feature set's distance map is
    found once for all the masks."""
    iod = float(inter_ocular(points))
    up = 0.3 * iod * up_direction(points)
    sets = {"eyes": (RIGHT_EYE, LEFT_EYE), "brows": (RIGHT_BROW, LEFT_BROW), "lips": (np.concatenate([OUTER_LIPS, INNER_LIPS]),),
            "nostrils": (NOSTRILS,)}
    far = {}
    for name, groups in sets.items():
        mask = np.zeros(shape, np.uint8)
        for group in groups:
            mask |= polygon_mask(np.vstack([points[group], points[group] + up]) if group[0] in BROWS else points[group], shape)
        if mask.any():
            far[name] = cv2.distanceTransform((mask == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    out = []
    for eyes, brows, lips in growths:
        radius = {"eyes": eyes, "brows": brows, "lips": lips, "nostrils": eyes / 2}
        mask = np.zeros(shape, bool)
        for name, distance in far.items():
            mask |= distance <= max(round(radius[name] * iod), 1)
        out.append(mask.astype(np.uint8))
    return out


def _surrounds(labels: np.ndarray, count: int, centre: np.ndarray, inner: float, outer: float, bins: int = 24) -> np.ndarray:
    """(count,) float: the share of directions around ``centre`` in which each labelled
    patch has a pixel between ``inner`` and ``outer`` px from it."""
    ys, xs = np.nonzero(labels)
    d = np.hypot(xs - centre[0], ys - centre[1])
    near = (d >= inner) & (d <= outer)
    sector = ((np.arctan2(ys[near] - centre[1], xs[near] - centre[0]) + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    seen = np.zeros((count, bins), bool)
    seen[labels[ys[near], xs[near]], sector] = True
    return seen.mean(1)


def foreign(skin: np.ndarray, points: np.ndarray, *, level: float = 0.3, least: float = 0.12) -> np.ndarray:
    """(h, w) bool: what lies on a face and is not the face.

    Candidates are the pixels of a face at (68, 2) ``points`` whose ``skin`` likelihood
    (h, w) float32 is under ``level``, outside its dark features held tight (eyes grown 0.08
    inter-ocular distances, brows lifted 0.3 and grown 0.1: dlib fits raised brows low).
    A connected patch of them is foreign when it rings an eye (it has pixels 0.3 to 0.65
    inter-ocular distances from the eye's centre, beyond any lashes, in 75% of the
    directions: a glasses rim, kept whole), or when most of it, and at least ``least`` squared inter-ocular distances, lies
    outside the features held loose (eyes grown 0.3, brows and lips 0.2): a strand of hair.
    An eyeliner wing or lashes stay by their eye and belong to the face. On the actor these
    are occluders that stay on top of the new face; on the user, hair or background that
    must not be pasted.
    """
    iod = float(inter_ocular(points))
    tight, loose = _dark_feature_masks(points, skin.shape, (0.08, 0.1, 0.1), (0.3, 0.2, 0.2))
    candidates = ((skin < level) & (tight == 0)).astype(np.uint8)
    count, labels = cv2.connectedComponents(candidates, connectivity=8)
    if count <= 1:
        return np.zeros(skin.shape, bool)
    area = np.bincount(labels.ravel(), minlength=count)
    outside = np.bincount(labels[(candidates > 0) & (loose == 0)], minlength=count)
    attached = np.zeros(count, bool)
    attached[labels[cv2.dilate(tight, np.ones((5, 5), np.uint8)) > 0]] = True
    keep = (outside >= least * least * iod * iod) & (outside >= 0.5 * area) & ~attached
    for eye in (RIGHT_EYE, LEFT_EYE):
        keep |= _surrounds(labels, count, points[eye].mean(0), 0.3 * iod, 0.65 * iod) >= 0.75
    keep[0] = False
    return cv2.dilate(keep[labels].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def entering(region: np.ndarray, skin: np.ndarray, points: np.ndarray, *, level: float = 0.5, depth: float = 0.2,
             kept: np.ndarray | None = None, zone: np.ndarray | None = None, outside: np.ndarray | None = None) -> np.ndarray:
    """(h, w) bool: what enters ``region`` (h, w) uint8 from its edge and is not the face of
    (68, 2) ``points``: each connected patch of the region's pixels whose ``skin``
    likelihood (h, w) float32 is under ``level``, off the features (their hulls grown 0.04
    inter-ocular distances) and the eyes' sockets (where :func:`socket_zone` is above 0: the
    lashes and shadows round an eye are the face's), that touches the region's outer edge,
    grown by 2 px off them (the likelihood fades over a strand's soft edge); of it, the part
    within ``depth`` inter-ocular distances of that edge. ``kept`` (h, w) bool: what was cut
    out of the region to stay on top (the actor's glasses rims), whose edges are no way in,
    nor the edges of the region's holes. ``zone`` and ``outside``: :func:`socket_zone` and
    :func:`off_features` of ``points`` where the caller has them (computed here when not
    given). On the warped user, the edge of her hair over a temple: :func:`foreign` takes
    only what is darker than its stricter level and larger than its least area, and the
    rest, under the actor's light, turns grey."""
    inside = region > 0
    whole = _holes_filled(region if kept is None else (inside | kept).astype(np.uint8))
    edge = inside & ~(cv2.erode(whole, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)
    if outside is None:
        outside = off_features(points, region.shape)
    if zone is None:
        zone = socket_zone(points, region.shape)
    off = inside & (outside > 0) & (zone <= 0)
    candidates = (off & (skin < level)).astype(np.uint8)
    count, labels = cv2.connectedComponents(candidates, connectivity=8)
    touching = np.zeros(count, bool)
    touching[labels[edge & (candidates > 0)]] = True
    touching[0] = False
    patches = cv2.dilate(touching[labels].astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    near = cv2.distanceTransform(whole, cv2.DIST_L2, cv2.DIST_MASK_5) <= depth * float(inter_ocular(points))
    return patches & off & near


def _holes_filled(region: np.ndarray) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: ``region`` (h, w) uint8 with every hole in it filled (what
    outside it does not reach the box's border)."""
    h, w = region.shape
    flood = np.zeros((h + 2, w + 2), np.uint8)
    flood[1:-1, 1:-1] = region > 0
    reached = flood.copy()
    cv2.floodFill(reached, None, (0, 0), 2)
    return (reached[1:-1, 1:-1] != 2).astype(np.uint8)


def seam_cost(target: np.ndarray, warped: np.ndarray, skin: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(h, w) float32 cost of the boundary passing through each pixel of the box: 2 per
    unit of non-skin likelihood in each picture (``skin``: the warped user's and the actor's,
    (h, w) float32 each), plus the gradient magnitude of their difference in grey levels
    over 4 (a membrane absorbs smooth differences)."""
    non_skin = 2.0 * (1.0 - skin[0]) + 2.0 * (1.0 - skin[1])
    diff = cv2.GaussianBlur(cv2.cvtColor(warped, cv2.COLOR_RGB2GRAY).astype(np.float32)
                            - cv2.cvtColor(target, cv2.COLOR_RGB2GRAY).astype(np.float32), (0, 0), 1.5)
    gx, gy = cv2.Sobel(diff, cv2.CV_32F, 1, 0, ksize=3) / 8, cv2.Sobel(diff, cv2.CV_32F, 0, 1, ksize=3) / 8
    return non_skin + np.sqrt(gx * gx + gy * gy) / 4.0


def _ray_extent(mask: np.ndarray, centre: np.ndarray, directions: np.ndarray, reach: float) -> np.ndarray:
    """(A,) the distance from ``centre`` along each direction to the last pixel of ``mask``
    that the ray reaches before it first leaves the mask (0 where it starts outside)."""
    radii = np.arange(0, reach, 1.0, dtype=np.float32)
    xs = (centre[0] + directions[:, :1] * radii).astype(np.float32)
    ys = (centre[1] + directions[:, 1:] * radii).astype(np.float32)
    inside = cv2.remap(mask.astype(np.uint8), xs, ys, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0
    first_out = np.where(inside.all(1), len(radii), np.argmin(inside, 1))
    return radii[np.maximum(first_out - 1, 0)]


def closed_path(cost: np.ndarray, max_step: int = 1) -> np.ndarray:
    """(A,) int: the rows ``j`` of an (A, M) cost grid, one per column ``a``, that form the
    cheapest closed path (``|j[a+1] - j[a]| <= max_step``, and from the last column back to
    the first), by dynamic programming from every start row at once."""
    angles, steps = cost.shape
    rows = np.arange(steps)
    offsets = np.arange(-max_step, max_step + 1)
    big = np.float64(1e18)
    # total[s, j]: cheapest path from start row s at column 0 to row j at the current column
    total = np.where(np.eye(steps, dtype=bool), cost[0][None, :].astype(np.float64), big)
    back = np.zeros((angles, steps, steps), np.int16)  # the row each step came from
    padded = np.full((steps, steps + 2 * max_step), big)
    for a in range(1, angles):
        padded[:, max_step:max_step + steps] = total
        # the cheapest of the rows a step may come from (from = to + offset), the first on ties
        best, pick = padded[:, :steps], np.zeros((steps, steps), np.int64)
        for k in range(1, len(offsets)):
            option = padded[:, k:k + steps]
            better = option < best
            best, pick = np.where(better, option, best), np.where(better, k, pick)
        back[a] = rows[None, :] + offsets[pick]
        total = best + cost[a][None, :]
    near = np.abs(rows[:, None] - rows[None, :]) <= max_step  # (last row, start row): the path closes
    closing = np.where(near, total.T, big)  # closing[j, s]: ending at row j, started at s
    start = int(np.argmin(closing.min(0)))
    path = np.zeros(angles, int)
    path[-1] = int(np.argmin(closing[:, start]))
    for a in range(angles - 1, 0, -1):
        path[a - 1] = back[a, start, path[a]]
    return path


def replaced_region(target: np.ndarray, warped: np.ndarray, valid: np.ndarray, actor: np.ndarray, user: np.ndarray,
                    skin: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(h, w) uint8 in {0, 1}: the region of the box whose pixels the user's face replaces.

    ``target`` and ``warped`` (h, w, 3) uint8 RGB: the actor's frame and the user's warped
    face over the box; ``valid`` (h, w) bool: where the warp reached; ``actor`` and ``user``
    (68, 2) float32 landmarks in box coordinates (the actor's, and the reenacted shape the
    user was warped to); ``skin``: the two pictures' :func:`skin_likelihood` (user, actor),
    computed here when not given.
    """
    if skin is None:
        skin = (skin_likelihood(warped, user), skin_likelihood(target, actor))
    shape = target.shape[:2]
    core = core_mask(actor, user, shape)
    limit = outline_mask(actor, shape) & outline_mask(user, shape) & valid.astype(np.uint8)
    centre = user[NOSE].mean(0).astype(np.float32)
    angles = np.arange(ANGLES) * (2 * np.pi / ANGLES)
    directions = np.stack([np.cos(angles), np.sin(angles)], 1).astype(np.float32)
    reach = float(np.hypot(*shape))
    outer = _ray_extent(limit, centre, directions, reach)
    inner = np.minimum(_ray_extent(core, centre, directions, reach), outer)
    fractions = np.linspace(0.0, 1.0, STEPS, dtype=np.float32)
    radii = inner[:, None] + (outer - inner)[:, None] * fractions[None, :]  # (A, M)
    xs = centre[0] + directions[:, :1] * radii
    ys = centre[1] + directions[:, 1:] * radii
    cost = cv2.remap(seam_cost(target, warped, skin), xs.astype(np.float32), ys.astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    path = closed_path(cost + OUTWARD * fractions[None, :])
    rows = np.arange(ANGLES)
    contour = np.stack([xs[rows, path], ys[rows, path]], 1)
    region = np.zeros(shape, np.uint8)
    cv2.fillPoly(region, [np.round(contour * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
    region &= limit
    region[foreign(skin[1], actor) | foreign(skin[0], user)] = 0
    return region
