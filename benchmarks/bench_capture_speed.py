"""Speed and memory of the monocular capture, printed and written as JSON.

Per-frame time of the capture chain (LKTracker + LandmarkAnchor + ParticleFilter +
LaplacianInit + LMMeshTracker + FeatureVertices + TrackingMonitor, framework
included) in streaming mode on one core (BLAS limited to one thread), the
first frame's work (detection, meshing, factorisation) reported apart:

* the real clip ``single_face.mp4`` (640x360) through ``graphs/capture2d.yaml``;
* synthetic clips at 640x480 (face 250 px) and 1024x768 (face 400 px).

With ``--memory N``: peak RSS of streaming runs of the demo graph (capture,
metrics, capture.npz / .csv / overlay.mp4 writers) of 100 and N frames on
320x240 synthetic clips, each in a fresh process.

    python benchmarks/bench_capture_speed.py --json benchmarks/results/capture_speed.json
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from nodeflow_capture.shared_data import shared_data_dir
from results_io import markdown_table, write_doc_table, write_results

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph

ROOT = Path(__file__).resolve().parents[1]
CHAIN = ("lk", "anchor", "pf", "guess", "lm", "features", "monitor")


def chain_times(profiler) -> dict:
    """Per-frame chain time (frames 1..), first-frame work, per-node medians, overhead."""
    nodes = {nid.split("/")[-1]: s for nid, s in profiler.nodes.items()}
    chain = [nodes[n] for n in CHAIN if n in nodes]
    n = min(len(s.samples) for s in chain)
    per_node = np.stack([np.frombuffer(s.samples, np.int64)[-n:] for s in chain]) / 1e6
    frames = np.frombuffer(profiler.frame_samples, np.int64)[-n:] / 1e6
    total = per_node.sum(axis=0)
    first_work = {nid: float(np.frombuffer(s.samples, np.int64)[0] / 1e6)
                  for nid, s in profiler.nodes.items() if len(s.samples)}
    others = [s for nid, s in nodes.items() if nid not in (*CHAIN, "src") and len(s.samples) >= n]
    other = (np.stack([np.frombuffer(s.samples, np.int64)[-n:] for s in others]).sum(axis=0) / 1e6
             if others else np.zeros(n))
    overhead = frames - total - other
    return {
        "frames": int(n),
        "chain_ms_median": float(np.median(total[1:])),
        "chain_ms_p90": float(np.percentile(total[1:], 90)),
        "framework_overhead_ms_median": float(np.median(overhead[1:])),
        "per_node_ms_median": {name: float(np.median(per_node[i, 1:])) for i, name in
                               enumerate(n_ for n_ in CHAIN if n_ in nodes)},
        "first_frame_ms": first_work,
    }


def run_case(graph_path: Path, inputs: dict, overrides: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as out:
        graph = load_graph(graph_path, inputs, overrides, out)
        outcome = run_graph(graph, out, progress=False)
        if outcome.status != "ok":
            raise SystemExit(outcome.error)
        return chain_times(outcome.profiler)


def memory_child(frames: int) -> None:
    with tempfile.TemporaryDirectory() as out:
        graph = load_graph(ROOT / "graphs" / "demo.yaml", {"frames": frames},
                           ["src.width=320", "src.height=240", "src.face_height=120"], out)
        outcome = run_graph(graph, out, progress=False)
        assert outcome.status == "ok", outcome.error
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def peak_rss_kib(frames: int) -> int:
    out = subprocess.run([sys.executable, __file__, "--memory-child", str(frames)], check=True,
                         capture_output=True, text=True)
    return int(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true", help="also rewrite its table in docs/performance.md")
    parser.add_argument("--memory", type=int, default=0, metavar="N", help="also compare N vs 100 frames")
    parser.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(args.memory_child)
        return
    results: dict = {}
    data = shared_data_dir()
    if data is not None:
        results["single_face.mp4 640x360"] = run_case(
            ROOT / "graphs" / "capture2d.yaml", {"video": str(data / "video" / "single_face.mp4")}, [])
    synth = ROOT / "graphs" / "ablations" / "synthetic.yaml"
    results["synthetic 640x480, face 250 px"] = run_case(synth, {}, [])
    results["synthetic 1024x768, face 400 px"] = run_case(
        synth, {}, ["src.width=1024", "src.height=768", "src.face_height=400"])
    for name, r in results.items():
        nodes = ", ".join(f"{k} {v:.2f}" for k, v in r["per_node_ms_median"].items())
        print(f"{name}: chain {r['chain_ms_median']:.2f} ms/frame median (p90 {r['chain_ms_p90']:.2f}), "
              f"framework {r['framework_overhead_ms_median']:.3f} ms; {nodes}")
    if args.memory:
        rss = {100: peak_rss_kib(100), args.memory: peak_rss_kib(args.memory)}
        results["peak_rss_kib"] = rss
        print(f"peak RSS: 100 frames {rss[100] / 1024:.1f} MiB, {args.memory} frames "
              f"{rss[args.memory] / 1024:.1f} MiB ({rss[args.memory] / rss[100]:.3f}x)")
    write_results(args.json, results)
    if args.docs:
        write_doc_table("performance.md", "capture_speed", speed_table(results))


def speed_table(results: dict) -> str:
    """The per-clip table of docs/performance.md from this benchmark's results."""
    header = ["clip", "chain ms/frame median (p90)", *CHAIN, "framework"]
    rows = []
    for name, r in results.items():
        if not isinstance(r, dict) or "chain_ms_median" not in r:
            continue
        nodes = r["per_node_ms_median"]
        rows.append([name, f"{r['chain_ms_median']:.1f} ({r['chain_ms_p90']:.1f})",
                     *(f"{nodes[n]:.2f}" if n in nodes else "" for n in CHAIN),
                     f"{r['framework_overhead_ms_median']:.2f}"])
    return markdown_table(header, rows)


if __name__ == "__main__":
    main()
