"""``nodeflow evaluate RUN_DIR``: score a capture against reference landmarks of the same clip.

Registered through the ``nodeflow.commands`` entry point::

    nodeflow evaluate runs/carphone --reference ../shared/data/reference/carphone_pristine.npz

Without ``--reference`` the shared data's ``reference/<clip>.npz`` is used
when the run's video has one. Writes ``reference_score.json`` (the summary
and the per-frame NME, ``null`` where undefined) and ``reference_nme.png``
(the per-frame curve beside the trackers' own disagreement, invalid frames
shaded) into the run folder and prints the summary.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from nodeflow_capture.evaluation.reference import (
    ReferenceScore,
    load_reference,
    per_frame_json,
    percent,
    score_capture,
    score_landmarks68,
)
from nodeflow_capture.io.landmarks import read_openface_csv
from nodeflow_capture.io.run_folder import CAPTURE_NPZ, LANDMARKS68_CSV, MANIFEST_JSON
from nodeflow_capture.io.run_folder import CaptureKeys as K
from nodeflow_capture.markup import load_markup
from nodeflow_capture.shared_data import shared_data_dir

from nodeflow import jsonfile
from nodeflow.errors import EXIT_OK, UserError


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``evaluate`` to the ``nodeflow`` command line."""
    ev = sub.add_parser("evaluate", help="score a capture run against reference landmarks (NME per frame)")
    ev.add_argument("run_dir", type=Path, help="a run folder holding capture.npz")
    ev.add_argument("--reference", type=Path, default=None,
                    help="reference landmarks .npz (default: the shared data's reference/<clip>.npz)")
    ev.add_argument("--markup", default="capture44", help="markup of the capture's feature points")
    ev.add_argument("--no-plot", action="store_true", help="write no reference_nme.png")
    ev.set_defaults(handler=_evaluate)


def _clip_reference(run_dir: Path) -> Path:
    manifest = run_dir / MANIFEST_JSON
    video = None
    if manifest.is_file():
        graph = json.loads(manifest.read_text()).get("graph") or {}
        video = (graph.get("inputs") or {}).get("video")
    root = shared_data_dir()
    if video is None or root is None:
        raise UserError(f"{run_dir}: no --reference given and none found for the run's input; pass "
                        "--reference FILE.npz")
    path = root / "reference" / f"{Path(str(video)).stem}.npz"
    if not path.is_file():
        raise UserError(f"no reference landmarks for {video} (looked for {path}); pass --reference")
    return path


def score_run(run_dir: Path, reference: Path, markup_name: str = "capture44") -> ReferenceScore:
    """The :class:`ReferenceScore` of a run folder's ``capture.npz`` against a reference file."""
    capture = run_dir / CAPTURE_NPZ
    if not capture.is_file():
        raise UserError(f"{run_dir}: no {CAPTURE_NPZ} (is it a capture run folder?)")
    with np.load(capture) as data:
        missing = {K.VERTICES, K.VALID, K.FEATURE_INDEX} - set(data.files)
        if missing:
            raise UserError(f"{capture}: no {', '.join(sorted(missing))} array")
        points = data[K.VERTICES][:, data[K.FEATURE_INDEX]]
        valid = data[K.VALID]
    return score_capture(points, valid, load_reference(reference), load_markup(markup_name))


def plot_score(score: ReferenceScore, title: str, path: Path) -> None:
    """Per-frame NME of the capture and of the trackers against each other; invalid frames shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=110)
    t = np.arange(len(score.capture))
    for i in np.flatnonzero(~score.valid):
        ax.axvspan(i - 0.5, i + 0.5, color="0.85", lw=0)
    ax.plot(t, 100 * score.trackers, color="0.45", lw=1.2, label="the two trackers against each other")
    ax.plot(t, 100 * score.capture, color="tab:red", lw=1.6, label="capture against their mean")
    ax.set_xlabel("frame")
    ax.set_ylabel("NME, % of the outer-eye-corner distance")
    ax.set_title(title + " (gray: frames the capture marks invalid)", fontsize=9)
    ax.set_xlim(-0.5, len(t) - 0.5)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)




def _evaluate(args: argparse.Namespace) -> int:
    run_dir = args.run_dir
    reference = args.reference or _clip_reference(run_dir)
    score = score_run(run_dir, reference, args.markup)
    summary = score.summary()
    report = {"reference": str(reference), "summary": summary, "nme": per_frame_json(score.capture),
              "trackers_nme": per_frame_json(score.trackers), "valid": score.valid.tolist()}
    (run_dir / "reference_score.json").write_text(jsonfile.dumps(report, indent=1))
    if not args.no_plot:
        plot_score(score, f"{run_dir.name} against {reference.name}", run_dir / "reference_nme.png")
    print(f"{run_dir}: {summary['valid_frames']} of {summary['frames']} frames valid "
          f"({summary['missed_face_frames']} with a face marked invalid)")
    print(f"  NME against the trackers' mean: mean {percent(summary['nme_mean'])}, median "
          f"{percent(summary['nme_median'])}, p95 {percent(summary['nme_p95'])}, worst valid frame "
          f"{percent(summary['nme_max'])}")
    print(f"  the trackers against each other: mean {percent(summary['trackers_nme_mean'])}")
    landmarks = run_dir / LANDMARKS68_CSV
    if landmarks.is_file():
        success, points = read_openface_csv(landmarks)
        s68 = score_landmarks68(points, success, load_reference(reference)).summary()
        report["landmarks68"] = s68
        (run_dir / "reference_score.json").write_text(jsonfile.dumps(report, indent=1))
        carried = float(np.isfinite(points[success]).all(axis=-1).mean()) if success.any() else 0.0
        print(f"  {LANDMARKS68_CSV}, all 68 points: mean {percent(s68['nme_mean'])}, median "
              f"{percent(s68['nme_median'])}, p95 {percent(s68['nme_p95'])} ({100 * carried:.1f} % carried); "
              f"the trackers against each other {percent(s68['trackers_nme_mean'])}")
    return EXIT_OK
