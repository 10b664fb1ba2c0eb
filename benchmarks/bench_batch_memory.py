"""Peak memory of batch mode over long clips: it must not grow with the clip (packets spilled).

Each run is a fresh process: ``graphs/ablations/synthetic.yaml`` (SyntheticFace
at 640x480 -> the capture core -> Metrics) in ``--mode batch`` without the
cache, for each clip length; the peak resident set size (``ru_maxrss``) is
printed and written as JSON, with the batch cache's entry for a clip of the
first length for comparison.

    python benchmarks/bench_batch_memory.py --frames 1000 10000 --json benchmarks/results/batch_memory.json
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results_io import RESULTS, markdown_table, write_doc_tables, write_results

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT / "graphs" / "ablations" / "synthetic.yaml"
RESULTS_JSON = RESULTS / "batch_memory.json"


def child(frames: int) -> None:
    from nodeflow.graph import load_graph
    from nodeflow.runs import run_graph

    with tempfile.TemporaryDirectory() as out:
        graph = load_graph(GRAPH, {"frames": frames}, [], out)
        t0 = time.perf_counter()
        outcome = run_graph(graph, out, mode="batch", progress=False)
        seconds = time.perf_counter() - t0
        assert outcome.status == "ok", outcome.error
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, seconds)


def measure(frames: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(frames)], check=True,
                         capture_output=True, text=True, cwd=ROOT)
    rss_kib, seconds = out.stdout.strip().splitlines()[-1].split()
    return {"frames": frames, "peak_rss_mib": int(rss_kib) / 1024, "seconds": float(seconds)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child)
        return
    results = []
    for frames in args.frames:
        r = measure(frames)
        results.append(r)
        print(f"batch mode, {frames} frames at 640x480: peak RSS {r['peak_rss_mib']:.0f} MiB, "
              f"{r['seconds']:.0f} s ({1000 * r['seconds'] / frames:.1f} ms/frame)", flush=True)
    summary = {"graph": str(GRAPH.relative_to(ROOT)), "runs": results}
    write_results(args.json or (RESULTS_JSON if args.docs else None), summary)
    if args.docs:
        write_doc_tables(doc_tables(summary))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io)."""
    rows = [[f"{r['frames']:,}", f"{r['peak_rss_mib']:.0f}", f"{1000 * r['seconds'] / r['frames']:.1f}"]
            for r in results["runs"]]
    return {"batch_memory": ("performance.md",
                             markdown_table(["frames (640x480)", "peak RSS MiB", "ms a frame"], rows))}


if __name__ == "__main__":
    main()
