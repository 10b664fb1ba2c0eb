"""Framework overhead and streaming memory, printed and written as JSON.

Overhead: a Counter source followed by a chain of ``--nodes`` Identity nodes
over ``--frames`` timestamps, in streaming and batch mode; the per node per
frame figure subtracts a run of the source alone. Memory: peak RSS of
streaming runs of different lengths, each in a fresh process.

    python benchmarks/bench_framework.py --json benchmarks/results/framework.json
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

from nodeflow import REGISTRY
from nodeflow.batch import BatchRunner
from nodeflow.graph import load_graph
from nodeflow.node import Node
from nodeflow.ports import Input, Output
from nodeflow.stream import StreamRunner

RESULTS_JSON = RESULTS / "framework.json"


@REGISTRY.register
class PerFrameIdentity(Node):
    """Identity without a vectorised batch form: batch mode calls it frame by frame."""

    x = Input()
    y = Output()

    def process(self, timestamp, x):
        return {"y": x}


def chain_yaml(frames: int, nodes: int, size: int, node_type: str = "Identity") -> str:
    lines = ["name: chain", "nodes:", f"  n0: {{type: Counter, params: {{count: {frames}, size: {size}}}}}"]
    previous = "n0.value"
    for i in range(1, nodes + 1):
        lines.append(f"  n{i}: {{type: {node_type}, inputs: {{x: {previous}}}}}")
        previous = f"n{i}.y"
    return "\n".join(lines) + "\n"


def load_chain(frames: int, nodes: int, size: int = 1, node_type: str = "Identity"):
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as fh:
        fh.write(chain_yaml(frames, nodes, size, node_type))
    return load_graph(fh.name)


def time_stream(frames: int, nodes: int) -> float:
    graph = load_chain(frames, nodes, node_type="PerFrameIdentity")
    t0 = time.perf_counter()
    for _ in StreamRunner(graph).run():
        pass
    return time.perf_counter() - t0


def time_batch(frames: int, nodes: int, node_type: str = "PerFrameIdentity") -> float:
    graph = load_chain(frames, nodes, node_type=node_type)
    t0 = time.perf_counter()
    BatchRunner(graph).run()
    return time.perf_counter() - t0


def time_batch_vectorised(frames: int, nodes: int) -> float:
    return time_batch(frames, nodes, "Identity")


def best_of(fn, repeats: int, *args) -> float:
    return min(fn(*args) for _ in range(repeats))


def rss_child(frames: int) -> None:
    """Run a streaming chain of 1,000-float packets and print the peak RSS in KiB."""
    graph = load_chain(frames, 10, size=1000)
    for _ in StreamRunner(graph).run():
        pass
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def peak_rss_kib(frames: int) -> int:
    out = subprocess.run([sys.executable, __file__, "--rss-child", str(frames)],
                         check=True, capture_output=True, text=True)
    return int(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--nodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, help="write the figures here")
    parser.add_argument("--rss-child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its tables in docs/performance.md")
    args = parser.parse_args()
    if args.rss_child:
        rss_child(args.rss_child)
        return

    results: dict = {"frames": args.frames, "nodes": args.nodes}
    modes = (("stream", time_stream), ("batch", time_batch),
             ("batch_vectorised", time_batch_vectorised))
    for mode, fn in modes:
        full = best_of(fn, args.repeats, args.frames, args.nodes)
        source_only = best_of(fn, args.repeats, args.frames, 0)
        per_node_us = (full - source_only) / (args.frames * args.nodes) * 1e6
        results[mode] = {"total_s": full, "source_only_s": source_only,
                         "per_frame_us": full / args.frames * 1e6,
                         "per_node_per_frame_us": per_node_us}
        print(f"{mode:>16}: {args.nodes} nodes x {args.frames} frames in {full:.3f} s "
              f"(source alone {source_only:.3f} s) -> {per_node_us:.2f} us per node per frame "
              f"(target < 50 us)")

    rss = {n: peak_rss_kib(n) for n in (100, 1_000, 10_000)}
    results["peak_rss_kib"] = rss
    results["rss_ratio_1000_vs_100"] = rss[1_000] / rss[100]
    results["rss_ratio_10000_vs_100"] = rss[10_000] / rss[100]
    print(f"peak RSS streaming (10 nodes, 8 KB packets): 100 frames {rss[100] / 1024:.1f} MiB, "
          f"1,000 frames {rss[1_000] / 1024:.1f} MiB ({results['rss_ratio_1000_vs_100']:.3f}x), "
          f"10,000 frames {rss[10_000] / 1024:.1f} MiB ({results['rss_ratio_10000_vs_100']:.3f}x)"
          " (target within 1.10x)")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


MODES = {"stream": "stream", "batch": "batch (node called per frame)",
         "batch_vectorised": "batch (vectorised `process_batch`)"}


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io): overhead per mode, streaming memory."""
    overhead = markdown_table(["mode", "µs per node per frame"],
                              [[label, f"{results[mode]['per_node_per_frame_us']:.2f}"]
                               for mode, label in MODES.items()])
    rss = {int(n): kib for n, kib in results["peak_rss_kib"].items()}  # JSON keys are strings
    memory = markdown_table(["frames", "peak RSS MiB", "against 100 frames"],
                            [[f"{n:,}", f"{kib / 1024:.1f}", f"{kib / rss[100]:.3f}x"]
                             for n, kib in rss.items()])
    return {"framework": ("performance.md", overhead), "framework_memory": ("performance.md", memory)}


if __name__ == "__main__":
    main()
