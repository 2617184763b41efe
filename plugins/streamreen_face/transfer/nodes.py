"""Nodes of the face transfer: ``warper`` (shape and appearance transfer) and ``blender``
(Poisson compositing in the perception-based colour space)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any
from functools import lru_cache

import numpy as np

from streamreen import Caps, Frame, Node, prop

from ..srcdb.nodes import DatabaseNode, DbProps
from .composite import BLENDS, composite
from .face import ALIGNS, GLASSES, LIPS, RING_SCALES, SEAMS, Reference, transfer_face
from .masks import seam_mask
from .lip_edges import lower_lip_edges
from .lips import teeth_shown
from .mouth import lay_interior
from .shape_transfer import dissolve_weights, smoothed_target
from .warp import triangulate, with_ring

MATCHED = frozenset({"landmarks", "source_frame", "selection"})


@dataclass(kw_only=True)
class WarperProps(DbProps):
    w_nr: float = prop(0.65, min=0, max=1, doc="weight of the target shape (E_nr); the source shapes get 1 - w_nr (paper: 0.65)")
    alpha_prev: float = prop(0.1, min=0, max=1, doc="weight of frame t-1 in the smoothed target shape (paper: 0.1)")
    alpha_cur: float = prop(0.8, min=0, max=1, doc="weight of frame t (paper: 0.8)")
    alpha_next: float = prop(0.1, min=0, max=1, doc="weight of frame t+1 (paper: 0.1)")
    seam: str = prop("skin", choices=SEAMS, doc="the replaced region: every feature of both faces bounded in skin (skin), or the user's feature hull at rest within the actor's (paper)")
    seam_iod: float = prop(0.0, min=0, doc="seam=skin: find the seam on the face scaled so its eyes are at most this many px apart, then scale it back (cheaper: the cost falls with the square of the scale); 0: at full size")
    wait: int = prop(30, min=1, doc="frames a frame may wait for the next cluster centre's selection; then the previous one serves alone")
    dissolve: int = prop(5, min=1, doc="frames over which a change of selection is spread at least: the paper's in-between interpolation averaged over that many frames (1: the paper's)")
    mouth: str = prop("actor", choices=("user", "actor"), doc="whose mouth interior (teeth, tongue) shows inside the user's lips: actor, the actor's own, so that it does what the actor's mouth does (not in the paper); user, the selected source frame's, as the paper's texture transfer gives")
    lips: str = prop("actor", choices=LIPS, doc="actor: the inner lips open as far as the actor's and close where they close, with the actor's crease (transfer/lips.py; not in the paper); paper: the shape transfer's gap")
    eyelids: str = prop("actor", choices=LIPS, doc="actor: the eyes shut where the actor's shut, with the actor's lash line (transfer/lids.py; not in the paper); paper: the shape transfer's lids")
    irises: str = prop("actor", choices=LIPS, doc="actor: the user's irises are moved along each eye to where the actor's look, at most 0.2 eye widths (transfer/irises.py; not in the paper); paper: where the selected frames' look")
    lower_lip: str = prop("colour", choices=("colour", "landmarks"), doc="colour: each source frame's outer lower-lip landmarks are moved to where its lip's redness gives way to the chin's (transfer/lip_edges.py; not in the paper), so that a full lower lip is not carried onto the chin; landmarks: dlib's as tracked")
    align: str = prop("flow", choices=ALIGNS, doc="flow: the mixed source frames are each moved along their optical flow onto the layout their weights average to, a morph, so that a feature the landmarks do not pin is not drawn twice (transfer/morph.py; not in the paper); landmarks: mixed as the landmark warp leaves them (paper)")
    glasses: str = prop("auto", choices=GLASSES, doc="seam=skin: the actor's glasses rims stay on top of the new face where a track's faces are found to wear them (auto), on every frame (keep), or are not looked for (ignore) (not in the paper)")


class Warper(DatabaseNode):
    """Transfer the selected source face onto each target frame (paper 6.1).

    The reenacted landmarks come from the closed-form shape transfer; the source textures of
    the selections at the cluster centres before and after t are inverse-warped onto them
    through a landmark triangulation and cross-dissolved with the same weights (averaged
    over ``dissolve`` frames, so that close centres do not cut from one to the next; with
    ``align=flow`` as a morph, transfer/morph.py); the seam is
    the user's feature mask at rest carried by the same warp, intersected with the actor's.
    A selection with its own mouth (``matcher regions=split``) brings a second source frame
    per centre, blended in below the eyes; ``mouth=actor`` keeps the actor's mouth interior
    inside the reenacted inner lips (transfer/mouth.py).
    Adds ``reenacted_landmarks`` and ``transfer`` (box, warped image, seam) to frames with
    a face and a selection; others pass unchanged.
    """

    type_name = "warper"
    inputs = {"sink": Caps(meta=MATCHED)}
    provides = frozenset({"reenacted_landmarks", "transfer"})
    Props = WarperProps
    drop_late = False

    def check(self) -> None:
        super().check()
        p = self.props
        if abs(p.alpha_prev + p.alpha_cur + p.alpha_next - 1.0) > 1e-6:
            raise ValueError(f"alpha_prev + alpha_cur + alpha_next must be 1, found {p.alpha_prev + p.alpha_cur + p.alpha_next:g}")

    def lookahead(self) -> int:
        return self.props.wait + 1

    def start(self) -> None:
        super().start()
        db = self.db
        ref_pos = db.position_of(int(db.header["reference_frame"]))
        scale = RING_SCALES[self.props.seam]
        shape = with_ring(db.landmarks[ref_pos], scale)
        width, height = db.header["size"]
        self._reference = Reference(shape, triangulate(shape), seam_mask(db.landmarks[ref_pos], (height, width)) * 255, scale)
        self._held: deque[Frame] = deque()
        self._centres: dict[int, tuple[int, int]] = {}  # cluster centre frame -> database positions of the eyes' and the mouth's selection
        self._image = lru_cache(maxsize=8)(db.image)
        self._teeth = lru_cache(maxsize=256)(lambda pos: teeth_shown(self._image(pos), db.landmarks[pos]))
        edges = self.props.lower_lip == "colour"
        self._points = lru_cache(maxsize=256)(lambda pos: lower_lip_edges(self._image(pos), db.landmarks[pos]) if edges else db.landmarks[pos])
        self._rims: tuple[tuple[Any, Any], float | None] = ((None, None), None)  # (shot, face id), its rim evidence

    def process(self, frame: Frame, pad: str) -> list[Frame]:
        sel = frame.meta.get("selection")
        if sel is not None:
            mouth = (sel.get("mouth") or sel)["source_frame"]
            self._centres.setdefault(int(sel["center"]), (self.db.position_of(int(sel["source_frame"])), self.db.position_of(int(mouth))))
        self._held.append(frame)
        return self._release(final=False)

    def flush(self) -> list[Frame]:
        return self._release(final=True)

    def _ready(self, i: int, final: bool) -> bool:
        frame = self._held[i]
        if final:
            return True
        if i + 1 >= len(self._held):
            return False  # needs t + 1
        if frame.meta.get("selection") is None:
            return True
        t = frame.index
        if any(c >= t + self.props.dissolve // 2 for c in self._centres):
            return True
        return self._held[-1].index - t >= self.props.wait

    def _release(self, final: bool) -> list[Frame]:
        out = []
        while self._held and self._ready(0, final):
            frame = self._held.popleft()
            prev = out[-1] if out else getattr(self, "_last", None)
            nxt = self._held[0] if self._held else None
            out.append(self._repeat(frame, prev) if frame.meta.get("repeat") and prev is not None else self._transfer(frame, prev, nxt))
            self._last = out[-1]
        for c in [c for c in self._centres if self._held and c < self._held[0].index - 2 * self.props.wait]:
            del self._centres[c]
        return out

    @staticmethod
    def _repeat(frame: Frame, prev: Frame) -> Frame:
        """A repeated picture (the tracker's ``repeat``) gets the previous frame's transfer."""
        out = frame.replace()
        for key in ("reenacted_landmarks", "transfer"):
            if key in prev.meta:
                out.meta[key] = prev.meta[key]
        return out

    def _transfer(self, frame: Frame, prev: Frame | None, nxt: Frame | None) -> Frame:
        sel = frame.meta.get("selection")
        landmarks = frame.meta.get("landmarks")
        if sel is None or landmarks is None:
            return frame
        t = frame.index

        def neighbour(f: Frame | None, step: int) -> np.ndarray | None:
            if f is None or f.meta.get("landmarks") is None or f.index != t + step:
                return None
            return f.meta["landmarks"]

        p = self.props
        target = smoothed_target(neighbour(prev, -1), landmarks, neighbour(nxt, 1), (p.alpha_prev, p.alpha_cur, p.alpha_next))
        weights: dict[tuple[int, int], float] = {}
        for c, b in dissolve_weights(t, sorted(self._centres), p.dissolve).items():
            weights[self._centres[c]] = weights.get(self._centres[c], 0.0) + b
        chosen = list(weights.items())
        sources = [(self._points(eyes), self._image(eyes), b) for (eyes, _), b in chosen]
        mouth_sources = None
        if any(eyes != mouth for (eyes, mouth), _ in chosen):
            mouth_sources = [(self._points(mouth), self._image(mouth), b) for (_, mouth), b in chosen]
        track = (frame.meta.get("shot"), frame.meta.get("face_id"))
        before = self._rims[1] if self._rims[0] == track else None
        done = transfer_face(frame.image, target, landmarks, sources, self._reference, p.w_nr, p.seam,
                             mouth_sources=mouth_sources, mouth_actor=p.mouth == "actor", seam_iod=p.seam_iod,
                             glasses=p.glasses, rims_before=before, lips=p.lips,
                             teeth_of=[self._teeth(mouth) for (_, mouth), _ in chosen] if p.lips == "actor" else None,
                             eyelids=p.eyelids, irises=p.irises, align=p.align)
        if done is None:
            return frame
        reenacted, transfer = done
        self._rims = (track, transfer.get("rims"))
        transfer["sources"] = [int(self.db.indices[eyes]) for (eyes, _), _ in chosen]
        transfer["mouth_sources"] = [int(self.db.indices[mouth]) for (_, mouth), _ in chosen]
        transfer["betas"] = [b for _, b in chosen]
        out = frame.replace()
        out.meta["reenacted_landmarks"] = reenacted
        out.meta["transfer"] = transfer
        return out


@dataclass
class BlenderProps:
    feather: float = prop(9.0, min=0, doc="standard deviation in pixels of the Gaussian that blends the seam's boundary pixels (paper: 9)")
    shading: float = prop(0.5, min=0, max=2, doc="the user's coarse shading (a low-pass over the skin of this many inter-ocular distances) is exchanged for the actor's; 0: the user's own (paper)")
    sockets: float = prop(0.5, min=0, max=1, doc="with seam=skin, this share of the user's finer shading around the eyes (a low-pass of 0.08 inter-ocular distances, within 0.3 of them of each eye) is exchanged for the actor's, so that the user's dark sockets and rings do not come along whole; 0: the user's own (not in the paper)")
    detail: float = prop(1.0, min=0, max=1, doc="with seam=skin, this share of the fine detail the user's face lacks against the actor's picture is given back: the user's own detail amplified (at most twice), then the actor's grain, so that a softer or more compressed video does not read as waxy; 0: the user's as it is (not in the paper)")
    highlights: float = prop(1.0, min=0, max=1, doc="with seam=skin, this share of what the result's skin is brighter than the actor's skin around it allows is taken away softly, with the colour of the skin around it, so that the user's lit cheeks or a window's stripe down the nose do not come out whiter than the actor's light gives; 0: the Poisson solve's as it is (not in the paper)")
    color_space: str = prop("perceptual", choices=("perceptual", "rgb"), doc="where the blending runs: the Chong et al. 2008 space (paper) or plain RGB")
    blend: str = prop("poisson", choices=BLENDS, doc="poisson: the paper's Poisson blend; multiband: the user's face moved to the actor's skin colour statistics, then a Laplacian-pyramid blend (not in the paper)")


class Blender(Node):
    """Composite the warped source face into the target frame (paper 6.2).

    Poisson blending in the perception-based colour space of Chong et al. (guidance from the
    warped source inside the seam), back to RGB, then the seam's boundary pixels blended
    with a Gaussian of ``feather`` px; or, with ``blend=multiband``, the colour-statistics
    transfer and Laplacian-pyramid blend of transfer/multiband.py; all of it times the tracker's ``face_weight`` where
    a face fades in or out; then the actor's mouth interior where the warper brought one
    (``warper mouth=actor``). Frames without a ``transfer`` pass unchanged.
    """

    type_name = "blender"
    inputs = {"sink": Caps(meta=frozenset({"transfer"}))}
    Props = BlenderProps

    def start(self) -> None:
        self._frames = self._blended = 0

    def process(self, frame: Frame, pad: str) -> Frame:
        self._frames += 1
        transfer = frame.meta.get("transfer")
        weight = float(frame.meta.get("face_weight", 1.0))  # the tracker's fade
        if transfer is None or not transfer["seam"].any() or weight <= 0:
            return frame
        self._blended += 1
        p = self.props
        blended = composite(frame.image, transfer, p.feather, p.color_space, p.shading, weight, p.blend, p.sockets, p.detail,
                            p.highlights)
        return frame.replace(image=lay_interior(blended, transfer))

    def flush(self) -> None:
        passed = self._frames - self._blended
        self.post("info", f"reenacted {self._blended} of {self._frames} frames"
                  + (f"; {passed} without a usable face passed unchanged" if passed else ""))
