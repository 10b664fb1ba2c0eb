"""The capture on harder copies of the real clips: head rolls, zooms, an object across the mouth.

The real clips are easy footage: a frontal face, little roll, nothing in
front of it. Each probe (:mod:`nodeflow_capture.evaluation.probes`) moves a
clip's frames and its reference landmarks alike — a roll to 25° or 45° and
back, a zoom in to 1.4x or out to 0.65x and back, a roll with a zoom — or
pastes an object over the mouth (dark, or close to the skin's colour) from
frame 10 to 55 and keeps the references, which are where the face under it
is. Each is written as H.264 and run through ``graphs/ablations/real.yaml``
with the defaults; NME as in ``bench_real_clips.py`` (the 44 points against
the two trackers' mean, over the frames the capture marks valid). Prints
the figures, writes JSON, and with ``--docs`` the table in docs/accuracy.md
and the per-frame plot ``docs/real_probes_nme.png``.

    python benchmarks/bench_real_probes.py --docs
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from nodeflow_capture.evaluation.probes import write_probe
from nodeflow_capture.io.run_folder import METRICS_JSON
from nodeflow_capture.shared_data import shared_data_dir
from results_io import DOCS, RESULTS, markdown_table, save_figure, write_doc_tables, write_results
from tqdm import tqdm

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from nodeflow.threads import limit_threads

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "real_probes.json"
BOUNDS = {"single_face.mp4": 0.07, "carphone_pristine.mp4": 0.12}
"""The issue's bound on a valid frame's NME per clip."""
PROBES = [  # (clip, probe, kind, arguments)
    ("single_face.mp4", "roll to 25° and back", "roll_zoom", {"roll_deg": 25.0, "zoom": 0.0}),
    ("single_face.mp4", "roll to 45° and back", "roll_zoom", {"roll_deg": 45.0, "zoom": 0.0}),
    ("single_face.mp4", "zoom in to 1.4x and back", "roll_zoom", {"roll_deg": 0.0, "zoom": 0.4}),
    ("single_face.mp4", "zoom out to 0.65x and back", "roll_zoom", {"roll_deg": 0.0, "zoom": -0.35}),
    ("single_face.mp4", "a dark object across the mouth, frames 10-55", "occluder", {"skin": False}),
    ("single_face.mp4", "a skin-coloured object across the mouth, frames 10-55", "occluder", {"skin": True}),
    ("carphone_pristine.mp4", "roll to 25° and back", "roll_zoom", {"roll_deg": 25.0, "zoom": 0.0}),
    ("carphone_pristine.mp4", "roll to 20° with a zoom to 1.3x", "roll_zoom",
     {"roll_deg": 20.0, "zoom": 0.3}),
    ("carphone_pristine.mp4", "a skin-coloured object across the mouth, frames 10-55", "occluder",
     {"skin": True}),
]


def measure(clip: str, name: str, kind: str, args: dict, data: Path) -> dict:
    """One probe's ``metrics.json`` summary and per-frame NME."""
    with tempfile.TemporaryDirectory() as tmp:
        reference = data / "reference" / Path(clip).with_suffix(".npz")
        video, reference = write_probe(data / "video" / clip, reference, kind, args, Path(tmp))
        folder = Path(tmp) / "run"
        graph = load_graph(ROOT / "graphs" / "ablations" / "real.yaml",
                           {"video": str(video), "reference": str(reference)}, [], folder)
        outcome = run_graph(graph, folder, progress=False)
        if outcome.status != "ok":
            raise SystemExit(f"{name} ({clip}): {outcome.error}")
        metrics = json.loads((folder / METRICS_JSON).read_text())
    per_frame = [None if v is None else float(v) for v in metrics["per_frame_nme"]]
    bound = BOUNDS[clip]
    return {"clip": clip, "probe": name, "kind": kind, "frames": metrics["frames"],
            "valid_share": metrics["valid_share"],
            "folded_valid_frames": metrics["folded_valid_frames"], "nme": metrics["nme"],
            "trackers_nme": metrics["trackers_nme"]["mean"], "bound": bound,
            "valid_over_bound": int(sum(v is not None and v > bound for v in per_frame)),
            "per_frame_nme": per_frame}


def _pct(x: float | None) -> str:
    return "" if x is None else f"{100 * x:.2f} %"


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io)."""
    rows = []
    for r in results.values():
        valid = round(r["valid_share"] * r["frames"])
        rows.append([r["clip"], r["probe"], f"{_pct(r['nme']['mean'])} / {_pct(r['nme']['p95'])}",
                     _pct(r["nme"]["max"]), f"{valid} of {r['frames']}",
                     f"{r['valid_over_bound']} (over {100 * r['bound']:.0f} %)", r["folded_valid_frames"],
                     _pct(r["trackers_nme"])])
    table = markdown_table(["clip", "probe", "NME mean / p95, valid frames", "worst valid frame",
                            "frames valid", "valid frames over the clip's bound", "valid frames with a fold",
                            "the trackers against each other"], rows)
    return {"real_probes": ("accuracy.md", table)}


def plot(results: dict, path: Path) -> None:
    """Per-frame NME of every probe (gaps: frames the capture marks invalid), one panel per clip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    clips = sorted({r["clip"] for r in results.values()})
    fig, axes = plt.subplots(len(clips), 1, figsize=(11, 3.0 * len(clips)), dpi=110, squeeze=False)
    for ax, clip in zip(axes[:, 0], clips, strict=True):
        for r in results.values():
            if r["clip"] == clip:
                ax.plot([np.nan if v is None else 100 * v for v in r["per_frame_nme"]], lw=1.2,
                        marker=".", markersize=3, label=r["probe"])  # markers: lone valid frames
        ax.axhline(100 * BOUNDS[clip], color="0.3", ls="--", lw=1, label="the issue's bound on a valid frame")
        ax.set(title=clip, xlabel="frame", ylabel="NME, %", yscale="log")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name}, the table and the plot in docs/")
    args = parser.parse_args()
    data = shared_data_dir()
    if data is None:
        raise SystemExit("the shared data (../shared/data) is not there: no real clips to probe")
    results = {}
    with limit_threads(1):
        for clip, name, kind, probe_args in tqdm(PROBES, desc="probes", unit="probe"):
            r = measure(clip, name, kind, probe_args, data)
            results[f"{clip}: {name}"] = r
            valid = round(r["valid_share"] * r["frames"])
            tqdm.write(f"{clip} {name}: NME mean {_pct(r['nme']['mean'])}, p95 {_pct(r['nme']['p95'])}, "
                       f"worst valid frame {_pct(r['nme']['max'])}; {valid} of {r['frames']} valid, "
                       f"{r['valid_over_bound']} of them over {100 * r['bound']:.0f} %")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))
        plot(results, DOCS / "real_probes_nme.png")


if __name__ == "__main__":
    main()
