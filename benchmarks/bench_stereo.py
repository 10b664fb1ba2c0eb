"""Stereo capture on SyntheticStereo: 3D accuracy against the exact truth, and speed per frame pair.

The issue's clip: 640x480, focal length 800 px, the face 600 mm away, an 80 mm
baseline, 120 frames (``graphs/demo_stereo.yaml``; the right camera with gain
0.85 and offset +10, both drifting ±6 % in exposure, noise σ 1). Accuracy:
the triangulated vertices against the true 3D positions of the surface
points the left mesh was on at frame 0 (median, p95, mm) and the reprojection
error (px). Speed, one core: the per-frame work of the stereo capture — both
views' trackers (LK, particle filter, Laplacian guess, LM, features,
monitor) and the triangulation — median over frames 1..; the first frame's
epipolar matching (StereoMatch) apart. ``--runs`` fresh processes (the
accuracy is the same in each): the fastest run's timings, and the median of
the runs' per-pair medians beside them.

    python benchmarks/bench_stereo.py --docs      (or --json OUT.json [--model PATH/sfm_3448.npz])
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "stereo.json"
CHAIN = ("lk", "pf", "guess", "lm", "features", "monitor")


def run(model: str, frames: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        graph = load_graph(
            ROOT / "graphs" / "demo_stereo.yaml",
            {"frames": frames, "model": model},
            ["out.mesh3d=null", "out.video=null", "out.source_video=null"],
            out,
        )
        outcome = run_graph(graph, out, progress=False)
        if outcome.status != "ok":
            raise SystemExit(outcome.error)
        accuracy = json.loads((Path(out) / "metrics3d.json").read_text())
        left = json.loads((Path(out) / "metrics.json").read_text())
    nodes = outcome.profiler.nodes
    chain = [f"{view}/{n}" for view in ("left", "right") for n in CHAIN] + ["tri"]
    n = min(len(nodes[c].samples) for c in chain)
    per_node = np.stack([np.frombuffer(nodes[c].samples, np.int64)[-n:] for c in chain]) / 1e6
    total = per_node.sum(axis=0)[1:]
    match = np.frombuffer(nodes["match"].samples, np.int64)[0] / 1e6
    return {
        "frames": frames,
        "vertex_error_mm": accuracy["vertex_error_mm"],
        "reprojection_error_px": accuracy["reprojection_error_px"],
        "left_view_vertex_error_px": left["vertex_error_px"],
        "stereo_ms_per_pair_median": float(np.median(total)),
        "stereo_ms_per_pair_p90": float(np.percentile(total, 90)),
        "per_node_ms_median": {c: float(np.median(per_node[i, 1:])) for i, c in enumerate(chain)},
        "first_frame_match_ms": float(match),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--model", default="default", help="'default' or a Surrey Face Model .npz")
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its tables in docs/ (the default model)")
    parser.add_argument("--runs", type=int, default=3, help="fresh processes (default 3)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.docs and args.model != "default":
        parser.error("--docs describes the default model; leave --model out")
    if args.child:
        print(json.dumps(run(args.model, args.frames)))
        return
    command = [sys.executable, __file__, "--child", "--model", args.model, "--frames", str(args.frames)]
    runs = [json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout
                       .strip().splitlines()[-1]) for _ in range(args.runs)]
    medians = [x["stereo_ms_per_pair_median"] for x in runs]
    r = {**min(runs, key=lambda x: x["stereo_ms_per_pair_median"]), "runs": len(runs),
         "stereo_ms_per_pair_median_of_runs": float(np.median(medians))}
    e, p = r["vertex_error_mm"], r["reprojection_error_px"]
    print(
        f"3D vertex error median {e['median']:.3f} mm, p95 {e['p95']:.3f} mm (max {e['max']:.2f}); "
        f"reprojection error mean {p['mean']:.3f} px"
    )
    print(
        f"stereo capture {r['stereo_ms_per_pair_median']:.2f} ms per frame pair (p90 "
        f"{r['stereo_ms_per_pair_p90']:.2f}); first-frame matching {r['first_frame_match_ms']:.0f} ms"
    )
    write_results(args.json or (RESULTS_JSON if args.docs else None), r)
    if args.docs:
        write_doc_tables(doc_tables(r))


def doc_tables(r: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io): accuracy against the targets, and speed."""
    e, p, left = r["vertex_error_mm"], r["reprojection_error_px"], r["left_view_vertex_error_px"]
    accuracy = markdown_table(["figure", "measured", "target"], [
        ["3D vertex error, median", f"{e['median']:.3f} mm", "≤ 1.0"],
        ["3D vertex error, p95", f"{e['p95']:.3f} mm", "≤ 3.0"],
        ["reprojection error, mean", f"{p['mean']:.3f} px", "≤ 0.3"],
        ["left-view vertex error, median / p95", f"{left['median']:.3f} / {left['p95']:.3f} px", ""]])
    speed = markdown_table(["piece", "ms", "target"], [
        [f"both views' trackers and the triangulation, per frame pair, median (p90), the fastest of "
         f"{r['runs']} runs (median of the runs {r['stereo_ms_per_pair_median_of_runs']:.1f})",
         f"{r['stereo_ms_per_pair_median']:.1f} ({r['stereo_ms_per_pair_p90']:.1f})", "≤ 25"],
        ["the first frame's epipolar matching, once", f"{r['first_frame_match_ms']:.0f}", ""]])
    return {"stereo_accuracy": ("accuracy.md", accuracy), "stereo_speed": ("performance.md", speed)}


if __name__ == "__main__":
    main()
