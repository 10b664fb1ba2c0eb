"""Throughput of many-clip runs on a local Dask cluster: 1 worker against 2, same outputs.

Eight synthetic clips (``graphs/ablations/synthetic.yaml``: SyntheticFace ->
the full capture core -> Metrics; 60 frames at 640x480, one noise seed each)
run through ``nodeflow.executors`` on a ``LocalCluster`` of 1 and then 2
worker processes (one thread each); the cluster's start is not timed. The
outputs (every ``metrics.json``) are compared with a run of the local
executor.

    python benchmarks/bench_batch.py --json benchmarks/results/batch_scaling.json
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from results_io import RESULTS, markdown_table, write_doc_tables, write_results

from nodeflow.executors import DaskExecutor, LocalExecutor, Task, run_tasks

RESULTS_JSON = RESULTS / "batch_scaling.json"

GRAPH = Path(__file__).resolve().parents[1] / "graphs" / "ablations" / "synthetic.yaml"


def tasks(root: Path, clips: int, frames: int) -> list[Task]:
    return [Task(str(GRAPH), {"frames": frames, "seed": i}, (), str(root / f"clip{i}"), profile=False,
                 labels={"clip": f"seed {i}"}) for i in range(clips)]


def metrics(root: Path, clips: int) -> list[dict]:
    return [json.loads((root / f"clip{i}" / "metrics.json").read_text()) for i in range(clips)]


def timed(executor, batch: list[Task]) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    results = run_tasks(batch, executor, progress=False)
    return time.perf_counter() - t0, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clips", type=int, default=8)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    args = parser.parse_args()
    out: dict = {"clips": args.clips, "frames": args.frames}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        seconds, results = timed(LocalExecutor(), tasks(root / "local", args.clips, args.frames))
        out["local_s"] = seconds
        assert all(r["status"] == "ok" for r in results), results
        reference = metrics(root / "local", args.clips)
        for workers in (1, 2):
            executor = DaskExecutor(workers)
            try:
                seconds, results = timed(executor, tasks(root / f"dask{workers}", args.clips, args.frames))
            finally:
                executor.close()
            failed = [r for r in results if r["status"] != "ok"]
            same = not failed and metrics(root / f"dask{workers}", args.clips) == reference
            out[f"dask_{workers}_workers"] = {"seconds": seconds, "clips_per_s": args.clips / seconds,
                                              "same_outputs_as_local": same, "failed": failed}
    speedup = out["dask_2_workers"]["clips_per_s"] / out["dask_1_workers"]["clips_per_s"]
    out["speedup_2_vs_1"] = speedup
    print(f"{args.clips} clips x {args.frames} frames")
    print(f"  {'local executor':24}{out['local_s']:6.1f} s")
    for w in (1, 2):
        d = out[f"dask_{w}_workers"]
        label = f"dask, {w} worker{'s' if w > 1 else ''}"
        print(f"  {label:24}{d['seconds']:6.1f} s  {d['clips_per_s']:.2f} clips/s"
              f"  same outputs as local: {d['same_outputs_as_local']}")
    print(f"  2 workers / 1 worker: {speedup:.2f}x throughput")
    write_results(args.json or (RESULTS_JSON if args.docs else None), out)
    if args.docs:
        write_doc_tables(doc_tables(out))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io)."""
    local = results["local_s"]
    rows = [["local executor", f"{local:.1f}", f"{results['clips'] / local:.2f}", ""]]
    for w in (1, 2):
        d = results[f"dask_{w}_workers"]
        rows.append([f"Dask `LocalCluster`, {w} worker{'s' * (w > 1)}", f"{d['seconds']:.1f}",
                     f"{d['clips_per_s']:.2f}", "yes" if d["same_outputs_as_local"] else "no"])
    table = markdown_table([f"{results['clips']} clips of {results['frames']} frames", "seconds", "clips/s",
                            "same metrics.json as local"], rows)
    return {"batch_scaling": ("performance.md", table)}


if __name__ == "__main__":
    main()
