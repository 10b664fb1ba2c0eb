"""Speed and memory of the monocular capture, printed and written as JSON.

Per-frame time of the capture chain (LKTracker + LandmarkAnchor + ParticleFilter +
LaplacianInit + LMMeshTracker + FeatureVertices + TrackingMonitor, and
LandmarkFusion where the graph has it; framework included) in streaming mode
on one core (BLAS limited to one thread), the first frame's work (detection,
meshing, factorisation) reported apart:

* the real clip ``single_face.mp4`` (640x360) through ``graphs/capture2d.yaml``;
* synthetic clips at 640x480 (face 250 px) and 1024x768 (face 400 px).

Each case runs ``--runs`` times, each in a fresh process; the table gives the
fastest run's figures and the median over the runs of their medians. (This
shared machine runs up to 1.8x slower for stretches of minutes at a time; the
fastest of five is the code's speed,
the median of the runs what a user may see. Each run also times a fixed
workload — blur, remap, a matrix product — so runs of other days and
machines can be compared by it.)

With ``--memory N``: peak RSS of streaming runs of the demo graph (capture,
metrics, capture.npz / .csv / overlay.mp4 writers) of 100 and N frames on
320x240 synthetic clips, each in a fresh process.

    python benchmarks/bench_capture_speed.py --json benchmarks/results/capture_speed.json
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from nodeflow_capture.shared_data import shared_data_dir
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from nodeflow.threads import limit_threads

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "capture_speed.json"
CHAIN = ("lk", "anchor", "pf", "guess", "lm", "features", "monitor", "fusion")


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


def cases() -> dict[str, tuple[Path, dict, list[str]]]:
    """The clips timed: name -> (graph, inputs, overrides)."""
    synth = ROOT / "graphs" / "ablations" / "synthetic.yaml"
    out = {}
    data = shared_data_dir()
    if data is not None:
        out["single_face.mp4 640x360"] = (ROOT / "graphs" / "capture2d.yaml",
                                          {"video": str(data / "video" / "single_face.mp4")}, [])
    out["synthetic 640x480, face 250 px"] = (synth, {}, [])
    out["synthetic 1024x768, face 400 px"] = (synth, {}, ["src.width=1024", "src.height=768",
                                                          "src.face_height=400"])
    return out


def reference_workload_ms() -> float:
    """Milliseconds of a fixed single-threaded workload (image filtering, remapping, a small matrix
    product), median of five: this machine's speed at the time, to compare runs of other days by."""
    import cv2

    rng = np.random.default_rng(0)
    image = rng.uniform(0, 255, (360, 640)).astype(np.float32)
    maps = rng.uniform(0, 300, (2, 200, 200)).astype(np.float32)
    matrix = rng.normal(size=(300, 300))
    times = []
    previous = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(20):
                blurred = cv2.GaussianBlur(image, (0, 0), 2.0)
                cv2.remap(blurred, maps[0], maps[1], cv2.INTER_LINEAR)
                matrix @ matrix
            times.append(1000 * (time.perf_counter() - t0))
    finally:
        cv2.setNumThreads(previous)
    return float(np.median(times))


def case_in_a_fresh_process(name: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--case-child", name], check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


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
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    parser.add_argument("--memory", type=int, default=0, metavar="N", help="also compare N vs 100 frames")
    parser.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per case (default 5)")
    parser.add_argument("--case-child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(args.memory_child)
        return
    if args.case_child:
        with limit_threads(1):
            reference = reference_workload_ms()
        print(json.dumps({**run_case(*cases()[args.case_child]), "reference_workload_ms": reference}))
        return
    results: dict = {}
    for name in cases():
        runs = [case_in_a_fresh_process(name) for _ in range(args.runs)]
        best = min(runs, key=lambda r: r["chain_ms_median"])
        results[name] = {**best, "runs": len(runs),
                         "chain_ms_median_of_runs": float(np.median([r["chain_ms_median"] for r in runs])),
                         "chain_ms_median_every_run": [round(r["chain_ms_median"], 2) for r in runs]}
    for name, r in results.items():
        nodes = ", ".join(f"{k} {v:.2f}" for k, v in r["per_node_ms_median"].items())
        print(f"{name}: chain {r['chain_ms_median']:.2f} ms/frame median (p90 {r['chain_ms_p90']:.2f}), "
              f"framework {r['framework_overhead_ms_median']:.3f} ms; {nodes}")
    if args.memory:
        rss = {100: peak_rss_kib(100), args.memory: peak_rss_kib(args.memory)}
        results["peak_rss_kib"] = rss
        print(f"peak RSS: 100 frames {rss[100] / 1024:.1f} MiB, {args.memory} frames "
              f"{rss[args.memory] / 1024:.1f} MiB ({rss[args.memory] / rss[100]:.3f}x)")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io)."""
    return {"capture_speed": ("performance.md", speed_table(results))}


def speed_table(results: dict) -> str:
    """The per-clip table of docs/performance.md from this benchmark's results (a column per node of
    :data:`CHAIN` that some clip timed)."""
    cases = {name: r for name, r in results.items() if isinstance(r, dict) and "chain_ms_median" in r}
    timed = [n for n in CHAIN if any(n in r["per_node_ms_median"] for r in cases.values())]
    header = ["clip", "chain ms/frame median (p90), the fastest run", "median of the runs", *timed,
              "framework", "reference workload ms"]
    rows = []
    for name, r in cases.items():
        nodes = r["per_node_ms_median"]
        rows.append([name, f"{r['chain_ms_median']:.1f} ({r['chain_ms_p90']:.1f})",
                     f"{r['chain_ms_median_of_runs']:.1f} ({r['runs']} runs)",
                     *(f"{nodes[n]:.2f}" if n in nodes else "" for n in timed),
                     f"{r['framework_overhead_ms_median']:.2f}",
                     f"{r['reference_workload_ms']:.0f}" if "reference_workload_ms" in r else ""])
    return markdown_table(header, rows)


if __name__ == "__main__":
    main()
