"""The ``warper`` node hands its properties to the transfer: its reenacted landmarks follow
``w_nr`` and the paper's formula (with ``lips=actor`` the actor's lip gap) (a database stand-in holds the drawn user of the picture
tests, so no tracking runs)."""

from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest

from streamreen import Frame
from streamreen_face.srcdb import nodes as srcdb_nodes
from streamreen_face.transfer.lips import follow_actor
from streamreen_face.transfer.nodes import Blender, BlenderProps, Warper, WarperProps

from .test_picture import SIZE, Scene, draw_mark, reenacted


class OneFrameDatabase(SimpleNamespace):
    """What the warper reads of a source database, for one source frame (index 0)."""

    def position_of(self, frame_index):
        if frame_index != 0:
            raise KeyError(frame_index)
        return 0

    def image(self, pos):
        return self.picture


@pytest.fixture(scope="module")
def scene():
    return Scene()


def warped_frames(scene, monkeypatch, props, landmarks, count, picture=None):
    """The frames a warper with ``props`` makes of ``count`` actor frames with ``landmarks``,
    its database the user's one frame (``picture``, else the user's image)."""
    db = OneFrameDatabase(header={"reference_frame": 0, "size": [SIZE, SIZE]}, indices=np.array([0]),
                          landmarks=scene.user[None], picture=scene.user_image if picture is None else picture)
    monkeypatch.setattr(srcdb_nodes, "locate", lambda *args, **kwargs: ("user.srcdb", "key"))
    monkeypatch.setattr(srcdb_nodes, "load_fresh", lambda *args, **kwargs: db)
    warper = Warper(props)
    warper.start()
    out = []
    for t in range(count):
        frame = Frame(scene.actor_image, t, t, Fraction(1, 30))
        frame.meta.update(landmarks=landmarks, source_frame=0, selection={"center": t, "source_frame": 0})
        out += warper.process(frame, "sink")
    out += warper.flush()
    warper.stop()
    return out


@pytest.mark.parametrize(("w_nr", "lips"), [(0.65, "paper"), (0.3, "paper"), (0.65, "actor")])
def test_the_warper_reenacts_with_its_w_nr_and_lips(scene, w_nr, lips, monkeypatch):
    out = warped_frames(scene, monkeypatch, WarperProps(source="user.mp4", w_nr=w_nr, seam="paper", lips=lips), scene.actor, 3,
                        draw_mark(scene.user_image, scene.user, "left brow"))
    expected = reenacted(scene.actor.astype(np.float64), scene.user.astype(np.float64), w_nr)
    if lips == "actor":
        expected = follow_actor(expected, scene.actor)
    assert [f.index for f in out] == [0, 1, 2]
    for f in out:
        assert np.abs(f.meta["reenacted_landmarks"] - expected).max() < 1e-3
        assert f.meta["transfer"]["sources"] == [0] and f.meta["transfer"]["betas"] == [1.0]
    blended = Blender(BlenderProps())
    blended.start()
    assert (blended.process(out[0], "sink").image != scene.actor_image).any()  # the brow came


def test_the_warper_averages_the_rim_evidence_over_a_track_and_starts_again_on_a_new_one(scene, monkeypatch):
    """glasses=auto: each frame's evidence is the running average of the track's (shot and
    face id), so a bare face keeps a steady figure; a new shot starts from its own frame."""
    from streamreen_face.transfer import nodes as transfer_nodes
    from streamreen_face.transfer.glasses import rim_evidence

    db = OneFrameDatabase(header={"reference_frame": 0, "size": [SIZE, SIZE]}, indices=np.array([0]),
                          landmarks=scene.user[None], picture=scene.user_image)
    monkeypatch.setattr(srcdb_nodes, "locate", lambda *args, **kwargs: ("user.srcdb", "key"))
    monkeypatch.setattr(srcdb_nodes, "load_fresh", lambda *args, **kwargs: db)
    seen, coverages = [], iter([0.9, 0.1, 0.5, 0.3])  # as if each frame's rims covered these
    real = transfer_nodes.transfer_face

    def spy(*args, **kwargs):
        seen.append(kwargs["rims_before"])
        landmarks, transfer = real(*args, **kwargs)
        transfer["rims"] = rim_evidence(next(coverages), kwargs["rims_before"])
        return landmarks, transfer

    monkeypatch.setattr(transfer_nodes, "transfer_face", spy)
    warper = Warper(WarperProps(source="user.mp4"))
    warper.start()
    out = []
    for t, shot in enumerate((0, 0, 0, 1)):
        frame = Frame(scene.actor_image, t, t, Fraction(1, 30))
        frame.meta.update(landmarks=scene.actor, source_frame=0, selection={"center": t, "source_frame": 0}, shot=shot, face_id=0)
        out += warper.process(frame, "sink")
    out += warper.flush()
    warper.stop()
    assert seen == [None, 0.9, pytest.approx(0.82), None]


@pytest.mark.parametrize("irises", ["actor", "paper"])
def test_the_warper_turns_the_irises_only_with_irises_actor(scene, irises, monkeypatch):
    from streamreen_face.transfer import face as face_module

    calls = []
    monkeypatch.setattr(face_module, "follow_gaze", lambda texture, *args: calls.append(args) or (texture, np.zeros(2, np.float32)))
    out = warped_frames(scene, monkeypatch, WarperProps(source="user.mp4", seam="paper", irises=irises), scene.actor, 2)
    assert len(out) == 2 and all("transfer" in f.meta for f in out)
    assert len(calls) == (2 if irises == "actor" else 0)


@pytest.mark.parametrize("align", ["flow", "landmarks"])
def test_the_warper_hands_on_its_align(scene, align, monkeypatch):
    from streamreen_face.transfer import nodes as transfer_nodes

    seen = []
    real = transfer_nodes.transfer_face
    monkeypatch.setattr(transfer_nodes, "transfer_face", lambda *args, **kwargs: seen.append(kwargs["align"]) or real(*args, **kwargs))
    out = warped_frames(scene, monkeypatch, WarperProps(source="user.mp4", seam="paper", align=align), scene.actor, 2)
    assert len(out) == 2 and seen == [align, align]


@pytest.mark.parametrize("eyelids", ["actor", "paper"])
def test_the_warper_shuts_the_eyes_with_its_eyelids(scene, eyelids, monkeypatch):
    from streamreen_face.transfer.lids import LID_PAIRS, shut_lids

    shut = shut_lids(scene.actor, (1.0, 1.0))  # the actor's eyes closed
    out = warped_frames(scene, monkeypatch, WarperProps(source="user.mp4", seam="paper", eyelids=eyelids), shut, 3)
    gaps = [np.linalg.norm(f.meta["reenacted_landmarks"][u] - f.meta["reenacted_landmarks"][low]) for f in out
            for pairs in LID_PAIRS for u, low in pairs]
    if eyelids == "actor":
        assert max(gaps) < 0.01
    else:
        assert min(gaps) > 1.0  # a third of the user's open eye


@pytest.mark.parametrize("sockets, detail, highlights", [(0.0, 1.0, 0.4), (0.7, 0.0, 1.0)])
def test_the_blender_hands_its_socket_detail_and_highlight_shares_on(sockets, detail, highlights, monkeypatch):
    from streamreen_face.transfer import nodes as transfer_nodes

    seen = []
    monkeypatch.setattr(transfer_nodes, "composite", lambda image, transfer, *args: seen.append(args) or image)
    blender = Blender(BlenderProps(sockets=sockets, detail=detail, highlights=highlights))
    blender.start()
    frame = Frame(np.zeros((8, 8, 3), np.uint8), 0, 0, Fraction(1, 30))
    frame.meta["transfer"] = {"seam": np.ones((8, 8), np.uint8)}
    blender.process(frame, "sink")
    assert len(seen) == 1 and seen[0][-3:] == (sockets, detail, highlights)


@pytest.mark.parametrize("lower_lip", ["colour", "landmarks"])
def test_the_warper_finds_the_source_frames_lower_lip_only_with_lower_lip_colour(scene, lower_lip, monkeypatch):
    """lower_lip=colour: the source frame's landmarks go through transfer/lip_edges.py once
    (cached), and what it returns is what the transfer warps from."""
    from streamreen_face.transfer import nodes as transfer_nodes

    calls, handed = [], []
    moved = scene.user + np.float32(0.25)

    def edges(picture, points):
        calls.append(points)
        return moved

    real = transfer_nodes.transfer_face

    def spy(*args, **kwargs):
        handed.append(args[3][0][0])
        return real(*args, **kwargs)

    monkeypatch.setattr(transfer_nodes, "lower_lip_edges", edges)
    monkeypatch.setattr(transfer_nodes, "transfer_face", spy)
    out = warped_frames(scene, monkeypatch, WarperProps(source="user.mp4", seam="paper", lower_lip=lower_lip), scene.actor, 3)
    assert len(out) == 3 and len(handed) == 3
    if lower_lip == "colour":
        assert len(calls) == 1 and all(np.array_equal(h, moved) for h in handed)
    else:
        assert not calls and all(np.array_equal(h, scene.user) for h in handed)
