"""The capture on the shared real clips: all valid, loss at a cut, no face at all."""

from __future__ import annotations

import json

import numpy as np

from nodeflow.cli import main
from tests.nodes.test_graphs import GRAPHS


def _capture(shared_data, clip, out):
    code = main(["run", str(GRAPHS / "capture2d.yaml"), "-i", f"video={shared_data / 'video' / clip}",
                 "-o", str(out), "--no-progress"])
    return code, out


def test_single_face_every_frame_valid_and_jitter_reported(shared_data, tmp_path, capsys):
    code, out = _capture(shared_data, "single_face.mp4", tmp_path)
    assert code == 0
    cap = np.load(out / "capture.npz")
    assert cap["valid"].all() and len(cap["valid"]) == 72
    assert np.isfinite(cap["vertices"]).all()
    metrics = json.loads((out / "metrics.json").read_text())
    assert 0 < metrics["jitter_px"] < 2.0
    assert "jitter" in capsys.readouterr().out


def test_face_then_cut_is_declared_lost_and_nothing_is_invented(shared_data, tmp_path):
    code, out = _capture(shared_data, "face_noface.mov", tmp_path)
    assert code == 0
    valid = np.load(out / "capture.npz")["valid"]
    cut = 72
    assert valid[:cut].all()
    assert not valid[cut + 3:].any(), "no valid mesh on face-less frames"
    assert np.flatnonzero(~valid)[0] <= cut + 3
    assert np.isnan(np.load(out / "capture.npz")["vertices"][cut + 3:]).all()


def test_clip_without_a_face_ends_with_a_message_and_exit_code_4(shared_data, tmp_path, capsys):
    code, out = _capture(shared_data, "no_face.mp4", tmp_path)
    assert code == 4
    err = capsys.readouterr().err
    assert "no face was found" in err and "Traceback" not in err
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"

    def strict(constant):
        raise AssertionError(f"metrics.json holds a bare {constant}")
    assert json.loads((out / "metrics.json").read_text(), parse_constant=strict)["jitter_px"] is None


def test_tracking_resumes_when_the_face_comes_back(shared_data, tmp_path):
    import cv2

    def frames(clip, start, count):
        cap = cv2.VideoCapture(str(shared_data / "video" / clip))
        cap.set(cv2.CAP_PROP_POS_FRAMES, start)
        out = []
        for _ in range(count):
            ok, bgr = cap.read()
            assert ok
            out.append(cv2.resize(bgr, (640, 360), interpolation=cv2.INTER_AREA))
        cap.release()
        return out

    sequence = (frames("single_face.mp4", 0, 25) + frames("no_face.mp4", 0, 12)
                + frames("single_face.mp4", 25, 30))
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, bgr in enumerate(sequence):
        cv2.imwrite(str(folder / f"{i:04d}.png"), bgr)
    out = tmp_path / "out"
    code = main(["run", str(GRAPHS / "capture2d.yaml"), "-i", f"video={folder}/*.png", "-o", str(out),
                 "--no-progress"])
    assert code == 0
    valid = np.load(out / "capture.npz")["valid"]
    assert valid[:25].all()
    assert not valid[28:37].any(), "no mesh while the face is away"
    back = np.flatnonzero(valid[37:])
    assert len(back) and back[0] <= 3, "tracking resumes within 3 frames of the face's return"
    assert valid[37 + back[0]:].mean() > 0.9


def test_a_clip_without_a_face_in_a_batch_is_reported_not_fatal(shared_data, tmp_path, capsys):
    video = shared_data / "video"
    out = tmp_path / "batch"
    code = main(["batch", str(GRAPHS / "capture2d.yaml"), str(video / "no_face.mp4"),
                 str(video / "carphone_pristine.mp4"), "-o", str(out), "--no-progress"])
    assert code == 3
    runs = {r["clip"]: r for r in json.loads((out / "batch.json").read_text())["runs"]}
    assert runs["no_face"]["status"] == "failed" and runs["no_face"]["exit_code"] == 4
    assert "no face was found" in runs["no_face"]["error"]
    assert runs["carphone_pristine"]["status"] == "ok"
    assert np.load(out / "carphone_pristine" / "capture.npz")["valid"].all()


def _folded_valid_frames(out) -> int:
    from nodeflow_capture.capture.folds import folded
    from nodeflow_capture.geometry import signed_areas

    cap = np.load(out / "capture.npz")
    areas = signed_areas(cap["reference_vertices"], cap["triangles"])
    return sum(int(folded(v, cap["triangles"], areas).any())
               for v, ok in zip(cap["vertices"], cap["valid"], strict=True) if ok)


def test_real_clips_stay_on_the_face_against_the_reference_trackers(shared_data, tmp_path):
    from nodeflow_capture.evaluate_commands import score_run

    limits = {"single_face.mp4": (0.040, 0.07), "carphone_pristine.mp4": (0.07, 0.12)}
    for clip, (mean_limit, frame_limit) in limits.items():
        code, out = _capture(shared_data, clip, tmp_path / clip)
        assert code == 0
        score = score_run(out, shared_data / "reference" / clip.replace(".mp4", ".npz"))
        summary = score.summary()
        assert summary["nme_mean"] <= mean_limit, (clip, summary)
        assert summary["nme_max"] <= frame_limit, (clip, summary)
        assert summary["valid_frames"] >= 0.9 * summary["frames"], (clip, summary)
        assert _folded_valid_frames(out) == 0


def test_a_shifted_start_is_back_on_the_face_within_a_few_frames(shared_data, tmp_path):
    from nodeflow_capture.evaluate_commands import score_run
    from nodeflow_capture.evaluation.reference import load_reference

    reference = shared_data / "reference" / "single_face.npz"
    first = load_reference(reference).mean()[0]
    iod = np.linalg.norm(first[36] - first[45])
    shifted = first + [0.12 * iod, -0.08 * iod]
    points = tmp_path / "shifted.json"
    points.write_text(json.dumps({"points": shifted.tolist()}))
    out = tmp_path / "out"
    video = shared_data / "video" / "single_face.mp4"
    code = main(["run", str(GRAPHS / "capture2d.yaml"), "-i", f"video={video}", "-i", f"points={points}",
                 "-o", str(out), "--no-progress"])
    assert code == 0
    nme = score_run(out, reference).capture
    assert nme[0] > 0.13
    assert np.nanmax(nme[5:]) < 0.06, np.round(nme[:10], 3)


def test_an_object_across_the_mouth_leaves_no_valid_frame_off_the_face(shared_data, tmp_path):
    """single_face with a dark ellipse over its mouth (frames 10-55): the face may be lost while it is
    there, but no frame is valid with the mesh off the face — a re-detection on the covered face
    finds a "face" on an eye (kept valid at 71 % NME before ASMInit refused parts of the lost face)."""
    from nodeflow_capture.evaluation.probes import write_probe

    video, reference = write_probe(shared_data / "video" / "single_face.mp4",
                                   shared_data / "reference" / "single_face.npz", "occluder", {"skin": False},
                                   tmp_path)
    out = tmp_path / "run"
    code = main(["run", str(GRAPHS / "ablations" / "real.yaml"), "-i", f"video={video}", "-i",
                 f"reference={reference}", "-o", str(out), "--no-progress"])
    assert code == 0
    nme = [v for v in json.loads((out / "metrics.json").read_text())["per_frame_nme"] if v is not None]
    assert len(nme) >= 40 and max(nme) < 0.07, f"{len(nme)} valid frames, the worst at {max(nme):.3f}"


def test_the_landmark_fusion_places_the_mesh_nearer_the_references(shared_data, tmp_path):
    """The tracked mesh keeps the first frame's landmark error; the fused one (LandmarkFusion, the
    running mean offset of the per-frame fit) loses most of it (single_face: 3.27 -> 2.74 % NME)."""
    nme = {}
    for rate in ("0", "0.2"):
        out = tmp_path / rate
        code = main(["run", str(GRAPHS / "ablations" / "real.yaml"),
                     "-i", f"video={shared_data / 'video' / 'single_face.mp4'}",
                     "-i", f"reference={shared_data / 'reference' / 'single_face.npz'}",
                     "-i", f"fusion={rate}", "-o", str(out), "--no-progress"])
        assert code == 0
        nme[rate] = json.loads((out / "metrics.json").read_text())["nme"]["mean"]
    assert nme["0.2"] < 0.9 * nme["0"], nme
