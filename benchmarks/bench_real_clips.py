"""The capture on the real clips, scored against the two reference trackers' landmarks.

For every clip of ``../shared/data/video`` with reference landmarks
(``../shared/data/reference/<clip>.npz``): ``graphs/ablations/real.yaml``
(ASMInit + capture_core + ReferenceMetrics) with the defaults and with pure
tracking (``capture/anchor.variant=none``, the paper's LK + PF + LM without
the per-frame landmark fit), and ``graphs/capture2d.yaml`` for its 68-point
``landmarks68.csv``. NME = mean point distance over the distance between the
outer eye corners (iBUG 36 and 45), against the trackers' mean, over the
frames the capture marks valid. Prints the figures, writes JSON, and with
``--docs`` the table in docs/accuracy.md, the per-frame plot
``docs/real_clips_nme.png`` and the overlay contact sheets of carphone and
single_face (``docs/capture_carphone.jpg``, ``docs/capture_single_face.jpg``).

    python benchmarks/bench_real_clips.py --docs
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from nodeflow_capture.evaluate_commands import score_run
from nodeflow_capture.evaluation.reference import load_reference, score_landmarks68
from nodeflow_capture.io.landmarks import read_openface_csv
from nodeflow_capture.io.run_folder import CAPTURE_NPZ, LANDMARKS68_CSV, METRICS_JSON, OVERLAY_MP4
from nodeflow_capture.shared_data import shared_data_dir
from results_io import DOCS, RESULTS, markdown_table, save_figure, write_doc_tables, write_results

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from nodeflow.threads import limit_threads

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "real_clips.json"
VARIANTS = {"defaults": [], "pure tracking (no anchor)": ["capture/anchor.variant=none"]}
SHEETS = {  # clip -> (picture in docs/, frames, scale, side of the square crop around the face or 0)
    "carphone_pristine.mp4": ("capture_carphone.jpg", (0, 30, 60, 90, 119), 2.0, 0),
    "single_face.mp4": ("capture_single_face.jpg", (0, 24, 48, 71), 1.0, 300),
}


def contact_sheet(folder: Path, frames: tuple, scale: float, side: int) -> np.ndarray:
    """Frames of a capture run's overlay video side by side (BGR), cropped around the face when ``side``."""
    import cv2

    vertices = np.load(folder / CAPTURE_NPZ)["vertices"]
    reader = cv2.VideoCapture(str(folder / OVERLAY_MP4))
    tiles, index = [], 0
    while len(tiles) < len(frames):
        ok, image = reader.read()
        if not ok:
            raise SystemExit(f"{folder / OVERLAY_MP4}: ends before frame {frames[len(tiles)]}")
        if index in frames:
            if side:
                cx, cy = np.nanmean(vertices[index], axis=0) if np.isfinite(vertices[index]).any() else (
                    image.shape[1] / 2, image.shape[0] / 2)
                x0 = int(np.clip(cx - side / 2, 0, image.shape[1] - side))
                y0 = int(np.clip(cy - side / 2, 0, image.shape[0] - side))
                image = image[y0:y0 + side, x0:x0 + side]
            tiles.append(cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST))
        index += 1
    reader.release()
    return np.hstack(tiles)


def _run(graph: str, inputs: dict, overrides: list[str], out: Path) -> None:
    outcome = run_graph(load_graph(ROOT / "graphs" / graph, inputs, overrides, out), out, progress=False)
    if outcome.status != "ok":
        raise SystemExit(f"{graph} on {inputs['video']}: {outcome.error}")


def measure_clip(video: Path, reference: Path, sheet: Path | None = None) -> dict:
    """Both variants' ``metrics.json`` and the 68 points' summary of one clip (and its contact sheet)."""
    out: dict = {"video": video.name, "variants": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for label, overrides in VARIANTS.items():
            folder = Path(tmp) / label.split()[0]
            _run("ablations/real.yaml", {"video": str(video), "reference": str(reference)}, overrides, folder)
            out["variants"][label] = json.loads((folder / METRICS_JSON).read_text())
        folder = Path(tmp) / "capture2d"
        _run("capture2d.yaml", {"video": str(video)}, [], folder)
        success, points = read_openface_csv(folder / LANDMARKS68_CSV)
        out["landmarks68"] = score_landmarks68(points, success, load_reference(reference)).summary()
        out["trackers_per_frame"] = [None if not np.isfinite(v) else float(v)
                                     for v in score_run(folder, reference).trackers]
        if sheet is not None and video.name in SHEETS:
            import cv2

            _, frames, scale, side = SHEETS[video.name]
            picture = contact_sheet(folder, frames, scale, side)
            cv2.imwrite(str(sheet), picture, [cv2.IMWRITE_JPEG_QUALITY, 90])
            print(f"wrote {sheet}")
    return out


def _pct(x: float | None, digits: int = 2) -> str:
    return "—" if x is None else f"{100 * x:.{digits}f} %"


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """The real-clip table of docs/accuracy.md and the README's headline rows for these clips."""
    rows = []
    for name, clip in results["clips"].items():
        d, pure = clip["variants"]["defaults"], clip["variants"]["pure tracking (no anchor)"]
        n = d["nme"]
        rows.append([f"`{name}`", f"**{_pct(n['mean'])}** / {_pct(n['median'])} / {_pct(n['p95'])}",
                     _pct(n["max"]), _pct(clip["landmarks68"]["nme_mean"]), _pct(d["trackers_nme"]["mean"]),
                     f"{round(d['valid_share'] * d['frames'])} of {d['frames']}", d["folded_valid_frames"],
                     f"{_pct(pure['nme']['mean'])}, worst {_pct(pure['nme']['max'])}, "
                     f"{round(pure['valid_share'] * pure['frames'])} valid"])
    table = markdown_table(["clip", "NME mean / median / p95", "worst valid frame", "68 landmarks, mean",
                            "the trackers against each other", "frames valid", "valid frames with a fold",
                            "pure tracking (no anchor)"], rows)
    return {"real_clips": ("accuracy.md", table)}


def plot(results: dict, path: Path) -> None:
    """Per-frame NME of both variants beside the trackers' own disagreement, one panel per clip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    clips = results["clips"]
    fig, axes = plt.subplots(len(clips), 1, figsize=(8, 2.8 * len(clips)), dpi=110, squeeze=False)
    for ax, (name, clip) in zip(axes[:, 0], clips.items(), strict=True):
        for label, style in (("pure tracking (no anchor)", {"color": "tab:blue", "lw": 1.0, "ls": "--"}),
                             ("defaults", {"color": "tab:red", "lw": 1.6})):
            nme = np.array([np.nan if v is None else v for v in clip["variants"][label]["per_frame_nme"]])
            ax.plot(100 * nme, label=f"capture, {label}", **style)
        trackers = np.array([np.nan if v is None else v for v in clip["trackers_per_frame"]])
        ax.plot(100 * trackers, color="0.45", lw=1.2, label="the two trackers against each other")
        title = name if np.isfinite(trackers[-1]) else (
            f"{name} (no face in the references after frame {int(np.isfinite(trackers).sum())})")
        ax.set(title=title, xlabel="frame", ylabel="NME, %")
        ax.set_xlim(0, len(trackers) - 1)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name}, the tables and the plot in docs/")
    args = parser.parse_args()
    data = shared_data_dir()
    if data is None:
        raise SystemExit("the shared data (video, reference) is needed: set NODEFLOW_DATA")
    results: dict = {"clips": {}}
    with limit_threads(1):
        for reference in sorted((data / "reference").glob("*.npz")):
            videos = sorted((data / "video").glob(f"{reference.stem}.*"))
            if not videos:
                continue
            sheet = DOCS / SHEETS[videos[0].name][0] if args.docs and videos[0].name in SHEETS else None
            clip = measure_clip(videos[0], reference, sheet)
            results["clips"][videos[0].name] = clip
            for label, m in clip["variants"].items():
                print(f"{videos[0].name} {label}: NME mean {_pct(m['nme']['mean'])}, "
                      f"p95 {_pct(m['nme']['p95'])}, "
                      f"worst valid {_pct(m['nme']['max'])}; {m['valid_share']:.3f} of the frames valid, "
                      f"{m['folded_valid_frames']} with a fold; trackers {_pct(m['trackers_nme']['mean'])}")
            print(f"{videos[0].name} 68 landmarks: NME mean {_pct(clip['landmarks68']['nme_mean'])}")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))
        plot(results, DOCS / "real_clips_nme.png")


if __name__ == "__main__":
    main()
