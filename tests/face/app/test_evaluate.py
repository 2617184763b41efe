"""The eval figures on videos with known answers, and the eval command's errors."""

import json
import math

import cv2
import numpy as np
import pytest

import streamreen_face.app.evaluate as evaluation
from conftest import cut_short, run_cli
from streamreen_face.app.commands import write_sheet
from streamreen_face.app.evaluate import (change, decode, face_switches, detail_correlation, detail_zone, evaluate, expression_correlation, eyes_closed,
                                          frames_at, hull, bright_skin, mismatch_rate, mouth_open, moved_changes, outside_error, outside_psnr, pop_rate, show_through,
                                          skin_detail, skin_zone, gaze_difference,
                                          source_match_rate, state_agreement, swap_rate, track, tracked)
from streamreen_face.layout import inter_ocular
from streamreen_face.app.sheet import face_crop, small_faces

from ..synthetic import moving_clip, portrait, portrait_landmarks, write_video


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("eval")
    frames, _ = moving_clip(12, dx=1.0, dy=0.4, angle=0.3, scale=0.003)
    return write_video(folder / "clip.mp4", [f.image for f in frames])


def test_a_video_against_itself(clip):
    calls = []
    figures = evaluate(clip, clip, clip, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(i, 12) for i in range(1, 13)]
    assert figures["expr_corr"] == pytest.approx(1.0)
    assert figures["jitter_ratio"] == pytest.approx(1.0)
    assert figures["flicker_ratio"] == pytest.approx(1.0)
    assert math.isinf(figures["outside_psnr"])
    assert figures["face_rate"] == 1.0 and figures["frames"] == 12 and "target_frames" not in figures
    assert figures["mouth_agree"] == figures["eye_agree"] == 1.0 and figures["pop_rate"] == 0.0
    assert math.isnan(figures["identity_transfer"])  # d(T, S) = 0: undefined, not a number made up
    assert figures["swap_rate"] == 0.0 and figures["source_match_rate"] == 1.0  # the actor's own face, the user's too
    assert figures["touched_rate"] == 0.0 and figures["show_through"] == pytest.approx(1.0)
    assert figures["skin_detail"] == pytest.approx(1.0) and figures["gaze_error"] == 0.0 and figures["bright_skin"] == 0.0
    undocumented = [k for k in figures if k != "frames" and f"\n{k} " not in evaluation.__doc__]
    assert undocumented == []


def test_skin_detail_says_waxy_below_one_and_oversharpened_above():
    image, points = portrait(), portrait_landmarks()
    zone = skin_zone(points, image.shape[:2])
    iod = inter_ocular(points)
    assert zone.sum() > 0.3 * hull(points[17:68], image.shape[:2]).sum()
    assert not (zone & hull(points[36:42], image.shape[:2], grow=0.05, iod=iod)).any()  # the eyes are not skin
    noise = np.random.default_rng(0).normal(0, 20, image.shape[:2])[..., None]
    assert skin_detail(image, image, points) == pytest.approx(1.0)
    assert skin_detail(image, cv2.GaussianBlur(image, (0, 0), 3.0), points) < 0.6
    assert skin_detail(image, np.clip(image + noise, 0, 255).astype(np.uint8), points) > 1.3
    flat = np.full_like(image, 128)
    assert math.isnan(skin_detail(flat, image, points))  # a target without detail: no ratio made up


def test_bright_skin_sees_a_white_stripe_and_pale_cheeks_but_not_a_darker_face():
    image, points = portrait(), portrait_landmarks()
    assert bright_skin(image, image, points) == 0.0
    assert bright_skin(image, (image * 0.8).astype(np.uint8), points) == 0.0
    iod = inter_ocular(points)
    stripe = image.copy()
    x = int(points[27:31, 0].mean())
    cv2.rectangle(stripe, (x - int(0.06 * iod), int(points[27, 1])), (x + int(0.06 * iod), int(points[30, 1])), (250, 250, 250), -1)
    pale = np.clip(image.astype(np.float32) * 1.3, 0, 255).astype(np.uint8)
    striped, paled = bright_skin(image, stripe, points), bright_skin(image, pale, points)
    assert 0.005 < striped < 0.2  # the stripe is a small part of the skin
    assert paled > 0.5


def test_gaze_difference_is_how_far_apart_the_irises_sit_along_the_eyes():
    from streamreen_face.transfer.irises import turned_irises

    image, points = portrait(), portrait_landmarks()
    assert gaze_difference(image, image, points, points) == 0.0
    turned = np.clip(turned_irises(image.astype(np.float32), points, np.float32([0.12, 0.12])) + 0.5, 0, 255).astype(np.uint8)
    assert 0.06 < gaze_difference(image, turned, points, points) < 0.18


def test_a_width_whose_rows_pyav_pads(tmp_path):
    # 480 px of RGB is 1440 bytes, which PyAV pads to 1536: the decoded frames are not
    # contiguous, and dlib's face-recognition ResNet refuses such arrays
    frames, _ = moving_clip(4, dx=1.0)
    path = write_video(tmp_path / "w480.mp4", [f.image[:, 32:] for f in frames])
    import av

    with av.open(str(path)) as c:
        assert not next(c.decode(video=0)).to_ndarray(format="rgb24").flags["C_CONTIGUOUS"]
    figures = evaluate(path, path, path, embed=4)
    assert figures["face_rate"] == 1.0 and figures["expr_corr"] == pytest.approx(1.0)


def test_face_crop_and_when_faces_count_as_small():
    image = np.zeros((1000, 800, 3), np.uint8)
    lm = portrait_landmarks()  # spans about 95 px (x 180-270, y 85-180)
    crop = face_crop(image, lm)
    side = 2.2 * float(np.ptp(lm, 0).max())
    assert abs(crop.shape[0] - side) <= 2 and abs(crop.shape[1] - side) <= 2
    assert face_crop(image, lm + (-150, 0)).shape[1] < crop.shape[1]  # clipped at the left edge
    assert face_crop(image, None) is image
    assert face_crop(image, lm + (2000, 0)).shape[:2] == (crop.shape[0], 1)  # landmarks off the picture: not empty
    assert small_faces([lm, None, lm], 512) and not small_faces([lm * 2], 512) and not small_faces([None], 512)


def test_sheet_crops_small_faces_only(clip, tmp_path):
    # the astronaut's face spans a fifth of her 512 px picture: cropped as well
    assert write_sheet(clip, clip, str(tmp_path / "small.png")) == ["target", "target face", "result face"]
    big = [cv2.resize(portrait()[40:240, 120:330], (420, 400)) for _ in range(3)]
    path = write_video(tmp_path / "big.mp4", big)
    assert np.ptp(track(big[:1])[0][:, 1]) > 150  # found, and nearly half the height
    assert write_sheet(path, path, str(tmp_path / "big.png")) == ["target", "result"]
    assert cv2.imread(str(tmp_path / "small.png")).shape[1] > cv2.imread(str(tmp_path / "big.png")).shape[1]


def test_outside_psnr_ignores_the_face_only():
    rng = np.random.default_rng(0)
    t = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)]
    o = [t[0].copy()]
    lm = np.array([[20 + 24 * np.cos(a), 32 + 24 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 68)], np.float32)
    lm[36:42] = [28, 30]
    lm[42:48] = [36, 30]
    o[0][30:34, 30:34] = 0  # inside the face: not counted
    assert math.isinf(outside_psnr(t, o, [lm]))
    o[0][0:4, 60:64] = 0  # outside: counted
    assert outside_psnr(t, o, [lm]) < 40


def test_frame_differences_match_a_plain_reference():
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, 256, (2, 80, 90, 3), dtype=np.uint8)
    lm = portrait_landmarks()[:, :2] * 0.12 + 10
    inner = hull(lm[17:68], a.shape[:2])
    outside = ~hull(lm, a.shape[:2], grow=0.3)
    assert change(a, b, inner) == np.abs(b[inner].astype(float) - a[inner]).mean()
    assert outside_error(a, b, lm) == np.mean((a[outside].astype(float) - b[outside]) ** 2)
    assert outside_error(a, b, None) == np.mean((a.astype(float) - b) ** 2)
    assert math.isnan(change(a, b, np.zeros(a.shape[:2], bool)))


def test_mismatch_rate_and_expression_correlation():
    report = {"clusters": [{"start": 0, "end": 3, "source_frame": 2}, {"start": 4, "end": 6, "source_frame": 1}]}
    assert mismatch_rate(report) == 0.5
    report["clusters"][0]["mouth"] = {"source_frame": 5}  # split: the mouth's selection counts too
    assert mismatch_rate(report) == pytest.approx(2 / 3)
    assert math.isnan(expression_correlation([None] * 5, [None] * 5))


def test_frames_are_tracked_as_they_come():
    """eval streams the videos: a long one is never held whole."""
    read = []

    def images():
        for i in range(4):
            read.append(i)
            yield portrait()

    stream = tracked(images())
    image, landmarks = next(stream)
    assert read == [0] and image.shape == (512, 512, 3) and landmarks.shape == (68, 2)
    assert len(list(stream)) == 3


def test_frames_at_picks_frames_without_keeping_the_rest(clip):
    every = decode(clip)
    picked = frames_at(clip, [7, 2, 2, 99])
    assert sorted(picked) == [2, 7] and all(np.array_equal(picked[i], every[i]) for i in picked)


def test_figures_do_not_depend_on_the_header_stating_the_frame_count(tmp_path):
    """An MP4 states its frame count, so eval keeps the frames to embed on the way; an
    MPEG-TS does not, so it reads them again: the same figures either way."""
    frames, _ = moving_clip(12, dx=1.0, dy=0.4)
    a = [f.image for f in frames]
    b = [cv2.flip(im, 1) for im in a]
    c = [cv2.convertScaleAbs(x, alpha=0.9, beta=12) for x in a]
    figures = {}
    for ext in ("mp4", "ts"):
        paths = [write_video(tmp_path / f"{name}.{ext}", ims) for name, ims in (("s", a), ("t", b), ("o", c))]
        figures[ext] = evaluate(*paths, embed=4)
    assert json.dumps(figures["mp4"]) == json.dumps(figures["ts"])
    assert not any(math.isnan(v) for v in figures["mp4"].values())


def test_a_still_target_has_no_jitter_or_flicker_to_compare_with(tmp_path):
    still = write_video(tmp_path / "still.mp4", [portrait()] * 6, crf=0)
    figures = evaluate(still, still, still, embed=4)
    assert math.isnan(figures["jitter_ratio"]) and math.isnan(figures["flicker_ratio"])
    assert figures["face_rate"] == 1.0 and figures["frames"] == 6


def test_eval_command_reports_missing_files_and_writes_json(clip, tmp_path):
    r = run_cli("eval", "--source", str(clip), "--target", str(tmp_path / "none.mp4"), "--output", str(clip))
    assert r.returncode == 2 and "file not found" in r.stderr
    r = run_cli("eval", "--source", str(tmp_path), "--target", str(clip), "--output", str(clip))
    assert r.returncode == 2 and f"--source: a folder, not a file: {tmp_path}" in r.stderr
    out = tmp_path / "f.json"
    r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), "--json", str(out), "--sheet", str(tmp_path / "s.png"),
                "--embed-frames", "4")
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["face_rate"] == 1.0 and (tmp_path / "s.png").stat().st_size > 1000
    assert "expr_corr" in r.stdout


def test_a_partial_output_is_measured_on_the_frames_it_has_and_said_so(clip, tmp_path):
    partial = write_video(tmp_path / "partial.mp4", decode(clip)[:8])
    figures = evaluate(clip, clip, partial, embed=4)
    assert (figures["frames"], figures["target_frames"], figures["output_frames"]) == (8, 12, 8)
    r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(partial), "--embed-frames", "4")
    assert r.returncode == 0 and "warning: the output has 8 frames and the target 12: the figures cover only the first 8" in r.stderr


def test_an_output_cut_short_is_measured_up_to_where_it_breaks_off(tmp_path):
    frames, _ = moving_clip(40, dx=0.5, dy=0.2)
    whole = write_video(tmp_path / "whole.mp4", [f.image for f in frames])
    figures = evaluate(whole, whole, cut_short(whole, tmp_path / "cut.mp4"), embed=4)
    assert figures["target_frames"] == 40 and 0 < figures["output_frames"] == figures["frames"] < 40


def test_eval_checks_where_it_writes_before_measuring(clip, tmp_path):
    for flag in ("--json", "--sheet"):
        r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), flag, str(tmp_path / "no" / "f"))
        assert r.returncode == 2 and f"{flag} folder does not exist" in r.stderr and "expr_corr" not in r.stdout
    r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), "--sheet", str(tmp_path / "s.txt"))
    assert r.returncode == 2 and "use .png or .jpg" in r.stderr and "expr_corr" not in r.stdout
    r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), "--json", str(clip))
    assert r.returncode == 2 and "would write over the --output file" in r.stderr and clip.stat().st_size > 1000
    with pytest.raises(OSError, match="cannot write the contact sheet"):
        write_sheet(clip, clip, str(tmp_path / "sheet.unknown"))


def test_eval_refuses_an_output_of_another_size(clip, tmp_path):
    frames, _ = moving_clip(3)
    other = write_video(tmp_path / "other.mp4", [f.image[:480] for f in frames])
    r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(other))
    assert r.returncode == 2 and "the output is 512x480 and the target 512x512" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("which", ["source", "target", "output"])
def test_eval_on_a_file_that_is_not_a_video_stops_before_measuring(clip, tmp_path, which):
    bad = tmp_path / "notes.mp4"
    bad.write_text("not a video")
    paths = {"source": clip, "target": clip, "output": clip, which: bad}
    r = run_cli("eval", *[a for k, v in paths.items() for a in (f"--{k}", str(v))])
    assert r.returncode == 2 and r.stderr.strip() == f"error: {bad} is not a video file this build of FFmpeg can read (Invalid data found when processing input)"


def test_demo_refuses_an_unwritable_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run_cli("demo", "--output-dir", str(blocker / "sub"))
    assert r.returncode == 2 and "cannot write to" in r.stderr and "Traceback" not in r.stderr


def test_mismatch_only_for_self_reenactment(clip, tmp_path):
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"clusters": [{"start": 0, "end": 5, "source_frame": 9}, {"start": 6, "end": 11, "source_frame": 7}]}))
    assert evaluate(clip, clip, clip, report, embed=4)["mismatch"] == 0.5
    other = tmp_path / "user.mp4"
    other.write_bytes(clip.read_bytes())
    assert "mismatch" not in evaluate(other, clip, clip, report, embed=4)  # a cross pair has no right answer


def test_eval_refuses_a_report_of_other_videos(clip, tmp_path):
    other = tmp_path / "other.mp4"
    other.write_bytes(clip.read_bytes())
    clusters = [{"start": 0, "end": 2, "source_frame": 1}]
    for parameters, clusters, message in [({"source": str(other)}, clusters, f"was made with the source {other}, not {clip}"),
                                          ({"target": str(other)}, clusters, f"was made with the target {other}, not {clip}"),
                                          ({}, [{"start": 0, "end": 10**6, "source_frame": 1}], "has clusters up to frame 1000000, and the target only")]:
        report = tmp_path / "report.json"
        report.write_text(json.dumps({"parameters": parameters, "clusters": clusters}))
        r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), "--report", str(report))
        assert r.returncode == 2 and message in r.stderr and "expr_corr" not in r.stdout, r.stderr


def test_eval_refuses_a_report_that_is_not_one(clip, tmp_path):
    for text in ("not json", '{"clusters": [{"start": 0}]}', "[1, 2]"):
        bad = tmp_path / "report.json"
        bad.write_text(text)
        r = run_cli("eval", "--source", str(clip), "--target", str(clip), "--output", str(clip), "--report", str(bad))
        assert r.returncode == 2 and "not a matcher report" in r.stderr and "Traceback" not in r.stderr, r.stderr


def _with_gaps(mouth: float, eyes: float) -> np.ndarray:
    """The portrait's landmarks with the inner lips (62, 66) and every lid pair set ``mouth``
    and ``eyes`` inter-ocular distances apart, one above the other."""
    lm = portrait_landmarks().astype(np.float64).copy()
    iod = float(inter_ocular(lm))
    middle = (lm[62, 1] + lm[66, 1]) / 2
    lm[62, 1], lm[66, 1] = middle - mouth * iod / 2, middle + mouth * iod / 2
    lm[66, 0] = lm[62, 0]
    for top, bottom in ((37, 41), (38, 40), (43, 47), (44, 46)):
        middle = (lm[top, 1] + lm[bottom, 1]) / 2
        lm[top, 1], lm[bottom, 1] = middle - eyes * iod / 2, middle + eyes * iod / 2
        lm[bottom, 0] = lm[top, 0]
    assert inter_ocular(lm) == pytest.approx(iod, rel=0.02)  # the eye centres hardly moved
    return lm


def test_mouth_and_eye_states_at_their_thresholds():
    assert mouth_open(_with_gaps(0.061, 0.1)) and not mouth_open(_with_gaps(0.059, 0.1))
    assert eyes_closed(_with_gaps(0.0, 0.044)) and not eyes_closed(_with_gaps(0.0, 0.046))


def test_state_agreement_counts_frames_with_a_face_in_both():
    open_, shut = _with_gaps(0.1, 0.1), _with_gaps(0.0, 0.1)
    target = [open_, open_, shut, shut, None, open_]
    output = [open_, shut, shut, open_, open_, None]
    assert state_agreement(target, output, mouth_open) == 0.5  # 2 of the 4 frames with both
    assert state_agreement(target, output, eyes_closed) == 1.0  # every eye open
    assert math.isnan(state_agreement([None], [open_], mouth_open))


def test_pop_rate_counts_changes_beyond_the_targets_by_12_levels():
    target = [1.0, 1.0, 20.0, 3.0, float("nan")]
    output = [1.0, 13.5, 20.0, 15.0, 50.0]
    assert pop_rate(target, output) == 0.25  # 12.5 over; 12.0 is not more than 12; NaN left out
    assert math.isnan(pop_rate([], []))


def test_a_face_that_moves_fast_is_not_a_pop_and_one_that_changes_where_it_stands_is():
    """The portrait moved 6 px and turned 3 degrees between two frames; the output is the same
    face with twice the contrast, as a sharper user's face on the actor's moving head. The
    plain change inside the face counts that as a pop (more than 12 grey levels over the
    target's); with the motion taken out it is not. A dark patch over the eyes of the output,
    on frames where nothing moves, is."""
    image, points = portrait(), portrait_landmarks()
    h, w = image.shape[:2]
    turn = cv2.getRotationMatrix2D((w / 2, h / 2), 3.0, 1.0)
    turn[:, 2] += (6.0, 2.0)
    moved = cv2.warpAffine(image, turn, (w, h), borderMode=cv2.BORDER_REFLECT)
    moved_points = points @ turn[:, :2].T + turn[:, 2]
    mask = hull(moved_points[17:68], (h, w))
    contrast = lambda im: np.clip((im.astype(np.float32) - 128) * 2 + 128, 0, 255).astype(np.uint8)  # noqa: E731
    before, now = (image, contrast(image)), (moved, contrast(moved))
    plain = change(before[0], now[0], mask), change(before[1], now[1], mask)
    assert plain[1] - plain[0] > 12
    t_moved, o_moved = moved_changes(before, now, mask)
    assert t_moved < 3 and o_moved - t_moved < 4
    dark = contrast(image).copy()
    eyes = hull(points[17:48], (h, w), grow=0.1, iod=float(inter_ocular(points)))
    dark[eyes] //= 2
    t_still, o_still = moved_changes((image, contrast(image)), (image, dark), hull(points[17:68], (h, w)))
    assert t_still == 0 and o_still - t_still > 12


def _texture(seed: int, shape=(120, 160)) -> np.ndarray:
    """(H, W) float32 grey detail: noise smoothed to about a pixel, like hairs and lashes."""
    noise = np.random.default_rng(seed).normal(128, 40, shape).astype(np.float32)
    return cv2.GaussianBlur(noise, (0, 0), 1.0)


def test_detail_correlation_rises_with_the_actors_share_of_the_detail():
    actor, other = _texture(0), _texture(1)
    mask = np.zeros(actor.shape, bool)
    mask[20:100, 30:130] = True
    assert detail_correlation(actor, actor, mask) == pytest.approx(1.0)
    assert detail_correlation(actor, actor * 0.5 + 40, mask) == pytest.approx(1.0)  # contrast and level do not count
    shading = np.linspace(0, 120, actor.shape[1], dtype=np.float32)[None, :] ** 2 / 120
    assert detail_correlation(actor, actor + shading, mask) > 0.97  # nor smooth shading, as a Poisson membrane adds
    assert abs(detail_correlation(actor, other, mask)) < 0.1
    shares = [detail_correlation(actor, a * actor + (1 - a) * other, mask) for a in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert all(x < y for x, y in zip(shares, shares[1:])) and 0.3 < shares[2] < 0.9
    assert math.isnan(detail_correlation(actor, np.full_like(actor, 90), mask))  # no detail: not a number made up


def test_detail_zone_holds_the_brows_and_eyes_with_a_margin():
    lm = portrait_landmarks()
    zone = detail_zone(lm, (512, 512))
    iod = float(inter_ocular(lm))
    x, y = np.round(lm[[19, 24, 36, 45]]).astype(int).T
    assert zone[y, x].all() and zone[y - int(0.08 * iod), x].all()  # above the brows' tops: a higher brow is seen
    x, y = np.round(lm[[8, 57]]).astype(int).T
    assert not zone[y, x].any()  # not the chin or the lips


def test_show_through_sees_the_actors_brows_left_over_a_clean_paste():
    actor = portrait()
    lm = portrait_landmarks()
    assert show_through(actor, actor, lm) == pytest.approx(1.0)
    other = cv2.cvtColor(np.clip(_texture(2, actor.shape[:2]), 0, 255).astype(np.uint8), cv2.COLOR_GRAY2RGB)
    face = hull(lm, actor.shape[:2], grow=0.3)
    pasted = actor.copy()
    pasted[face] = other[face]  # another face's detail over all of the actor's
    clean = show_through(actor, pasted, lm)
    brows = hull(lm[17:27], actor.shape[:2], grow=0.1, iod=float(inter_ocular(lm)))
    double = pasted.copy()
    double[brows] = actor[brows]  # the actor's brows still there: double brows
    half = cv2.addWeighted(actor, 0.5, pasted, 0.5, 0)  # a translucent mask over the actor
    assert abs(clean) < 0.1 and clean < show_through(actor, double, lm) < show_through(actor, half, lm) < 1


def test_swap_and_source_match_from_embeddings():
    user, actor = np.zeros(128), np.eye(128)[0]
    targets = [actor, actor, actor, actor, None, actor]
    outputs = [0.2 * actor, 0.8 * actor, 0.5 * actor, None, 0.1 * actor, 0.45 * actor]
    # nearer the user: 0.2 and 0.45; 0.8 is nearer the actor, 0.5 a tie, None no face; the frame without the actor not counted
    assert swap_rate(user, targets, outputs) == 2 / 5
    assert source_match_rate(user, targets, outputs) == 3 / 5  # within 0.6 of the user: all but 0.8 and None
    assert source_match_rate(user, targets, outputs, threshold=0.45) == 1 / 5  # 0.45 is not below 0.45
    assert math.isnan(swap_rate(None, targets, outputs)) and math.isnan(source_match_rate(user, [None], [actor]))


def test_tracking_does_not_depend_on_how_busy_the_machine_is(monkeypatch):
    """On a machine so busy that every detection seems to take a second, the tracker's live
    time budget would skip detections; eval's tracker has none, as on a file."""
    import streamreen_face.track.tracking as tracking

    clock = iter(range(10**6))
    monkeypatch.setattr(tracking.time, "perf_counter", lambda: float(next(clock)))
    covered = portrait().copy()
    covered[60:220, 150:300] = 120  # the face under a flat patch: no scene cut, nothing to fit
    found = [lm is not None for lm in track([portrait(), covered, portrait(), covered, portrait()])]
    assert found == [True, False, True, False, True]


def test_face_switches_count_flips_within_a_shot_only():
    assert face_switches([]) == 0 and face_switches([(True, 0)]) == 0
    assert face_switches([(True, 0), (False, 0), (True, 0), (True, 0)]) == 2
    assert face_switches([(True, 0), (False, 1), (True, 2)]) == 0  # each flip at a cut
    assert face_switches([(False, 0), (False, 0), (True, 0)]) == 1


def test_a_face_that_comes_and_goes_is_seen_switching_and_touched_on_those_frames_only(tmp_path):
    frames, _ = moving_clip(12, dx=0.5)
    target = [f.image for f in frames]
    output = [cv2.convertScaleAbs(im, alpha=0.8, beta=30) if 4 <= i < 8 else im for i, im in enumerate(target)]
    paths = [write_video(tmp_path / f"{name}.mp4", ims, crf=0) for name, ims in (("t", target), ("o", output))]
    figures = evaluate(paths[0], paths[0], paths[1], embed=4)
    assert figures["face_switches"] == 2 and figures["touched_rate"] == pytest.approx(4 / 12)


def test_show_through_leaves_out_the_actors_glasses_rims_kept_on_purpose():
    """An output that keeps the actor's rims (drawn in) and has another face's detail
    everywhere else shows no actor through once the rims are left out (counted, they move
    the figure). On the bare face no rims are found."""
    from ..transfer.test_glasses import with_rims
    from ..transfer.test_region import box_of_face

    from streamreen_face.app.evaluate import target_rims

    bare, lm = box_of_face()  # the portrait enlarged to the footage's size
    actor, drawn = with_rims(bare, lm)
    other = cv2.cvtColor(np.clip(_texture(2, actor.shape[:2]), 0, 255).astype(np.uint8), cv2.COLOR_GRAY2RGB)
    face = hull(lm, actor.shape[:2], grow=0.3)
    output = actor.copy()
    output[face & ~drawn] = other[face & ~drawn]
    rims, evidence = target_rims(actor, lm, None)
    assert rims is not None and evidence >= 0.45
    from streamreen_face.transfer.region import _dark_feature_masks

    (features,) = _dark_feature_masks(lm, actor.shape[:2], (0.08, 0.1, 0.1))  # where rims are not looked for
    assert rims[drawn & detail_zone(lm, actor.shape[:2]) & (features == 0)].mean() > 0.9
    assert abs(show_through(actor, output, lm, rims)) < 0.1
    counted = show_through(actor, output, lm)
    assert abs(counted - show_through(actor, output, lm, rims)) > 0.05, "left out, the rims change the figure"
    assert target_rims(bare, lm, None)[0] is None
