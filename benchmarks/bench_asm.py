"""Speed and accuracy of ASMInit's face detection and landmark search, printed and written as JSON.

* Detection at 640x360 (ASMInit's video settings) on the frames of
  ``single_face.mp4`` (a face found by the first cascade) and on the frames of
  ``no_face.mp4`` scaled to 640x360 (every fallback tried: rotations, second
  frontal cascade, profile cascade on both sides).
* Fitting (after detection) on the held-out validation faces with the
  shipped model, for each search: the default regression search, the
  classical 1D and 2D profile searches, regression followed by profiles.

All on one core (BLAS limited to one thread); medians and 95th percentiles.
With ``--accuracy``: every search evaluated on all the held-out faces (as
``nodeflow asm eval`` does for one), a Markdown table beside the JSON and the
cumulative error curves of all of them in one PNG; and the default search on
the same faces each with a random occluder in front (as in training, from a
fixed seed): the error of the covered and of the visible landmarks, and how
many covered ones the fit reports covered.

    python benchmarks/bench_asm.py --json benchmarks/results/asm.json --accuracy --ced docs/asm_ced.png
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.asm.dataset import detection_matches, find_faces
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.evaluate import THRESHOLD, evaluate_faces, nme, plot_ced, summarise
from nodeflow_capture.asm.fit import fit_asm, start_shape
from nodeflow_capture.asm.model_file import ASMModel
from nodeflow_capture.asm.occlusion import covered_labels, occlude, occluder_mask, occluder_texture
from nodeflow_capture.shared_data import shared_data_dir
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

from nodeflow.threads import limit_threads

RESULTS_JSON = RESULTS / "asm.json"
SEARCHES = {"regression (default)": {"search": "regression"},
            "profiles 2D": {"search": "profiles", "profile": "2d"},
            "profiles 1D (classical)": {"search": "profiles", "profile": "1d"},
            "regression + profiles 2D": {"search": "regression+profiles", "profile": "2d"}}


def _stats(ms: list[float]) -> dict:
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)), "n": len(ms)}


def detection_times(detector: FaceDetector, frames: list[np.ndarray]) -> list[float]:
    times = []
    for gray in frames:
        t0 = time.perf_counter()
        detector.detect(gray)
        times.append(1000 * (time.perf_counter() - t0))
    return times


def video_frames(path: Path, count: int) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while len(frames) < count:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    cap.release()
    return frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="write the figures here")
    parser.add_argument("--faces", type=int, default=120, help="validation faces to time the fit on")
    parser.add_argument("--accuracy", action="store_true",
                        help="also evaluate every search on all held-out faces")
    parser.add_argument("--ced", type=Path, help="with --accuracy: write the error curves here (PNG)")
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--docs", action="store_true",
                        help=f"with --accuracy: also write {RESULTS_JSON.name} and its tables in docs/")
    args = parser.parse_args()
    if args.docs and not args.accuracy:
        parser.error("--docs needs --accuracy (the docs hold both tables)")
    data = shared_data_dir()
    if data is None:
        raise SystemExit("the shared data (faces68, video) is needed: set NODEFLOW_DATA")
    if args.docs and args.model:
        parser.error("--docs describes the shipped model: leave out --model")
    model = ASMModel.load(args.model)
    detector = FaceDetector()
    video_detector = FaceDetector(confirm_fallbacks=True)
    results: dict = {}
    with limit_threads(1):
        faces = video_frames(data / "video" / "single_face.mp4", 40)
        noface = [cv2.resize(g, (640, 360), interpolation=cv2.INTER_AREA)
                  for g in video_frames(data / "video" / "no_face.mp4", 40)]
        results["detect_640x360_face"] = _stats(detection_times(video_detector, faces))
        results["detect_640x360_no_face"] = _stats(detection_times(video_detector, noface))
        items = []
        for face in held_out_faces(model, data):
            if len(items) < args.faces:
                gray, _ = face.load()
                found = detector.detect(gray)
                if found is not None:
                    items.append((gray, start_shape(model, found)))
        results["fit"] = {}
        for label, change in SEARCHES.items():
            variant = dataclasses.replace(model, settings=dataclasses.replace(model.settings, **change))
            results["fit"][label] = _stats([fit_asm(variant, g, s).ms for g, s in items])
    print(f"{'':34}{'median ms':>10}{'p95 ms':>10}{'n':>6}")
    rows = [("detection 640x360, face", results["detect_640x360_face"]),
            ("detection 640x360, no face", results["detect_640x360_no_face"])]
    rows += [(f"fit: {k}", v) for k, v in results["fit"].items()]
    for label, r in rows:
        print(f"{label:34}{r['median_ms']:>10.1f}{r['p95_ms']:>10.1f}{r['n']:>6}")
    if args.accuracy:
        results["accuracy"] = accuracy(model, data, args.ced)
        results["occluded"] = occluded_accuracy(model, data)
        print(accuracy_table(results["accuracy"]))
        print(occluded_table(results["occluded"]))
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io): the searches' speed and accuracy."""
    rows = [["detection at 640x360, frames with a face (`single_face.mp4`)", results["detect_640x360_face"]],
            ["detection at 640x360, frames without (every fallback runs)", results["detect_640x360_no_face"]]]
    rows += [[f"search after detection: {label}", r] for label, r in results["fit"].items()]
    speed = markdown_table(["what", "ms median", "ms p95", "n"],
                           [[label, f"{r['median_ms']:.1f}", f"{r['p95_ms']:.1f}", r["n"]]
                            for label, r in rows])
    return {"asm_speed": ("performance.md", speed),
            "asm_accuracy": ("accuracy.md", accuracy_table(results["accuracy"])),
            "asm_occluded": ("accuracy.md", occluded_table(results["occluded"]))}


def held_out_faces(model: ASMModel, data: Path) -> list:
    """The model's validation faces among the shared data's annotated photos, in name order."""
    held_out = set(model.meta["validation_faces"])
    return [f for f in find_faces(data / "faces68" / "train") if f.name in held_out]


def accuracy(model: ASMModel, data: Path, ced: Path | None) -> dict:
    """Summaries (as ``nodeflow asm eval``) of every search on the model's held-out faces."""
    faces = held_out_faces(model, data)
    out, curves = {}, {}
    with limit_threads(1):
        for label, change in SEARCHES.items():
            variant = dataclasses.replace(model, settings=dataclasses.replace(model.settings, **change))
            found = evaluate_faces(variant, faces, progress=False)
            out[label] = summarise(found)
            curves[label] = [float(r.fit_errors.mean()) for r in found if r.detected]
    box = "detector box + mean shape (no search)"
    out[box] = {**out["regression (default)"], "fit": out["regression (default)"]["start"]}
    curves[box] = [float(r.start_errors.mean()) for r in found if r.detected]
    if ced is not None:
        plot_ced(curves, len(faces), ced)
    return out


def occluded_accuracy(model: ASMModel, data: Path, seed: int = 99) -> dict:
    """The default search on the held-out faces, each with a random occluder in front.

    The occluders are drawn as in training (:mod:`nodeflow_capture.asm.occlusion`;
    pieces of 20 other held-out photos or smooth skin) from ``seed``; the
    search starts from the detection on the uncovered photo, so what is
    measured is the fit, not the detector. Mean per-landmark NME of the
    covered and of the visible landmarks over the faces, and the share of
    covered (visible) landmarks whose covered probability is above 0.5.
    """
    faces = held_out_faces(model, data)
    detector = FaceDetector()
    rng = np.random.default_rng(seed)
    sources = [f.load()[0].astype(np.float32) for f in faces[:20]]
    covered_err, visible_err, p_covered, p_visible = [], [], [], []
    with limit_threads(1):
        for face in faces:
            gray, truth = face.load()
            found = detector.detect(gray)
            if found is None or not detection_matches(found, truth):
                continue
            side = max(gray.shape)
            alpha = occluder_mask(rng, side, truth)[:gray.shape[0], :gray.shape[1]]
            texture = occluder_texture(rng, side, sources)[:gray.shape[0], :gray.shape[1]]
            image = occlude(gray.astype(np.float32), alpha, texture).astype(np.uint8)
            under = covered_labels(alpha, truth)
            fit = fit_asm(model, image, start_shape(model, found))
            errors = nme(fit.points, truth)
            visible_err.append(float(errors[~under].mean()))
            if under.any():
                covered_err.append(float(errors[under].mean()))
            if fit.covered is not None:
                p_covered += fit.covered[under].tolist()
                p_visible += fit.covered[~under].tolist()
    out = {"faces": len(visible_err), "faces_with_covered_landmarks": len(covered_err),
           "covered_nme_mean": float(np.mean(covered_err)),
           "covered_nme_median": float(np.median(covered_err)),
           "visible_nme_mean": float(np.mean(visible_err)),
           "visible_nme_median": float(np.median(visible_err)),
           "covered_landmark_share": len(p_covered) / max(len(p_covered) + len(p_visible), 1)}
    if p_covered:
        out["covered_found"] = float(np.mean(np.asarray(p_covered) > 0.5))
        out["visible_called_covered"] = float(np.mean(np.asarray(p_visible) > 0.5))
    return out


def occluded_table(occ: dict) -> str:
    """Markdown table of :func:`occluded_accuracy`."""
    found = (f"{100 * occ['covered_found']:.0f} % / {100 * occ['visible_called_covered']:.1f} %"
             if "covered_found" in occ else "(no classifier)")
    return ("| faces (with covered landmarks) | covered landmarks, NME mean / median | visible landmarks, "
            "NME mean / median | reported covered: of the covered / of the visible |\n|---|---|---|---|\n"
            f"| {occ['faces']} ({occ['faces_with_covered_landmarks']}) | {occ['covered_nme_mean']:.4f} / "
            f"{occ['covered_nme_median']:.4f} | {occ['visible_nme_mean']:.4f} / "
            f"{occ['visible_nme_median']:.4f} | {found} |")


def accuracy_table(acc: dict) -> str:
    """Markdown table of :func:`accuracy`'s summaries."""
    head = (f"| search | mean NME | median NME | p95 NME | AUC@{THRESHOLD} | failure @{THRESHOLD} | "
            "jaw / brows / nose / eyes / mouth | detected |\n|---|---|---|---|---|---|---|---|")
    lines = [head]
    for label, summary in acc.items():
        f = summary["fit"]
        groups = " / ".join(f"{v:.3f}" for v in f["groups"].values())
        lines.append(f"| {label} | {f['mean_nme']:.4f} | {f['median_nme']:.4f} | {f['p95_nme']:.4f} | "
                     f"{f[f'auc@{THRESHOLD}']:.3f} | {f[f'failure_rate@{THRESHOLD}']:.3f} | {groups} | "
                     f"{summary['detected']} / {summary['faces']} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
