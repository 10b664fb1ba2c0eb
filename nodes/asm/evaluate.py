"""Evaluating an ASM on annotated faces (``nodeflow asm eval``).

Per face: detection (is the box on the annotated face?), the starting shape
and the fitted shape, each scored by the normalised mean error (NME: mean
point-to-point error over the inter-ocular distance, outer eye corners).
Summaries: mean and median NME overall and per group, AUC of the cumulative
error curve up to 0.08, failure rate (NME > 0.08), detection rate, time per
face for detection and fitting.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from nodeflow_capture.asm.dataset import Face, detection_matches
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.fit import best_fit, start_shape
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.asm.model_file import ASMModel
from tqdm import tqdm

THRESHOLD = 0.08


def nme(points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(N,) per-landmark errors over the outer-eye-corner distance of ``truth`` (N, 2)."""
    a, b = ibug68().normalise_by
    return np.linalg.norm(points - truth, axis=1) / np.linalg.norm(truth[a] - truth[b])


@dataclass
class FaceResult:
    """One face's evaluation: per-landmark NME of the start and of the fit, times, fitted points."""

    face: Face
    detected: bool
    start_errors: np.ndarray | None = None
    fit_errors: np.ndarray | None = None
    detect_ms: float = 0.0
    fit_ms: float = 0.0
    score: float = float("nan")
    points: np.ndarray | None = None

    @property
    def name(self) -> str:
        return self.face.name


def auc(errors: np.ndarray, threshold: float = THRESHOLD) -> float:
    """Area under the cumulative error curve on [0, threshold], normalised to 1."""
    grid = np.linspace(0, threshold, 801)
    curve = np.searchsorted(np.sort(errors), grid, side="right") / max(len(errors), 1)
    return float(np.sum(0.5 * (curve[1:] + curve[:-1]) * np.diff(grid)) / threshold)


def evaluate_faces(model: ASMModel, faces: list[Face], progress: bool = True) -> list[FaceResult]:
    """Detect and fit every face."""
    detector = FaceDetector()
    results = []
    for face in tqdm(faces, desc="evaluating", disable=not progress, unit="face"):
        gray, truth = face.load()
        t0 = time.perf_counter()
        candidates = detector.candidates(gray)
        detect_ms = 1000 * (time.perf_counter() - t0)
        if not candidates:
            results.append(FaceResult(face, False, detect_ms=detect_ms))
            continue
        detection, fit, fit_ms = best_fit(model, gray, candidates)
        if not detection_matches(detection, truth):
            results.append(FaceResult(face, False, detect_ms=detect_ms))
            continue
        start = start_shape(model, detection)
        results.append(FaceResult(face, True, nme(start, truth), nme(fit.points, truth),
                                  detect_ms, fit_ms, fit.score, fit.points))
    return results


def summarise(results: list[FaceResult]) -> dict:
    """The evaluation figures as a JSON-ready dict."""
    found = [r for r in results if r.detected]
    summary = {"faces": len(results), "detected": len(found),
               "detection_rate": len(found) / max(len(results), 1)}
    if not found:
        return summary
    for key in ("fit", "start"):
        per_point = np.stack([getattr(r, f"{key}_errors") for r in found])
        per_face = per_point.mean(axis=1)
        summary[key] = {
            "mean_nme": float(per_face.mean()), "median_nme": float(np.median(per_face)),
            "p95_nme": float(np.percentile(per_face, 95)),
            f"auc@{THRESHOLD}": auc(per_face),
            f"failure_rate@{THRESHOLD}": float(np.mean(per_face > THRESHOLD)),
            "failure_rate_counting_missed_faces": float(
                (np.sum(per_face > THRESHOLD) + len(results) - len(found)) / len(results)),
            "groups": {g: float(per_point[:, sl].mean()) for g, sl in ibug68().group_slices().items()},
        }
    summary["detect_ms"] = {"median": float(np.median([r.detect_ms for r in results])),
                            "p95": float(np.percentile([r.detect_ms for r in results], 95))}
    summary["fit_ms"] = {"median": float(np.median([r.fit_ms for r in found])),
                         "p95": float(np.percentile([r.fit_ms for r in found], 95))}
    return summary


def contact_sheet(results: list[FaceResult], path: Path, count: int = 12, tile: int = 200) -> None:
    """A grid of fits spread evenly over the error ranking, best to worst (truth green, fit red)."""
    import cv2

    found = sorted((r for r in results if r.detected), key=lambda r: float(r.fit_errors.mean()))
    if not found:
        return
    picks = [found[i] for i in np.unique(np.linspace(0, len(found) - 1, count).round().astype(int))]
    tiles = []
    for r in picks:
        gray, truth = r.face.load()
        lo, hi = truth.min(axis=0), truth.max(axis=0)
        centre, half = (lo + hi) / 2, 0.65 * float(np.max(hi - lo))
        scale = tile / (2 * half)
        affine = np.array([[scale, 0, tile / 2 - scale * centre[0]],
                           [0, scale, tile / 2 - scale * centre[1]]])
        crop = cv2.warpAffine(gray, affine, (tile, tile), flags=cv2.INTER_AREA)
        img = cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR)
        for pts, colour in ((truth, (80, 220, 80)), (r.points, (60, 60, 255))):
            for x, y in pts @ affine[:, :2].T + affine[:, 2]:
                cv2.circle(img, (round(x), round(y)), 2, colour, -1, cv2.LINE_AA)
        cv2.putText(img, f"NME {r.fit_errors.mean():.3f}", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (0, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % 6:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + 6]) for i in range(0, len(tiles), 6)]
    cv2.imwrite(str(path), np.vstack(rows))


def plot_ced(curves: dict, faces: int, path: Path) -> None:
    """Cumulative error curves (share of all ``faces`` below each NME; missed faces never are)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    for label, errors in curves.items():
        errs = np.sort(np.asarray(errors, np.float64))
        if len(errs):
            ax.plot(errs, np.arange(1, len(errs) + 1) / faces,
                    label=f"{label} (AUC@{THRESHOLD} {auc(errs) * len(errs) / faces:.3f})")
    ax.axvline(THRESHOLD, color="gray", lw=0.8, ls="--")
    ax.set(xlim=(0, 0.2), ylim=(0, 1), xlabel="NME (outer-eye-corner distance)",
           ylabel="share of faces", title=f"Cumulative error, {faces} faces")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_report(results: list[FaceResult], summary: dict, out: Path) -> list[Path]:
    """In ``out``: ``eval.json`` (summary, per-face rows), ``ced.png`` (cumulative error curves) and
    ``fits.png`` (fits from best to worst)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = [{"name": r.name, "detected": r.detected, "score": r.score, "detect_ms": r.detect_ms,
             "fit_ms": r.fit_ms,
             "nme": None if r.fit_errors is None else float(r.fit_errors.mean()),
             "start_nme": None if r.start_errors is None else float(r.start_errors.mean())} for r in results]
    json_path, png_path = out / "eval.json", out / "ced.png"
    json_path.write_text(json.dumps({"summary": summary, "faces": rows}, indent=1))
    plot_ced({"ASM fit": [r["nme"] for r in rows if r["nme"] is not None],
              "detector box + mean shape": [r["start_nme"] for r in rows if r["start_nme"] is not None]},
             len(rows), png_path)
    sheet = out / "fits.png"
    contact_sheet(results, sheet)
    return [json_path, png_path, sheet]
