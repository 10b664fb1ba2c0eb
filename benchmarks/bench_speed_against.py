"""The capture chain's speed against another commit's, on this machine now, printed and written as JSON.

A figure of another day says little on a machine whose speed drifts (the
same code has measured a third slower from one week to the next). This runs
the other commit's own ``benchmarks/bench_capture_speed.py`` (in its own
checkout and environment) and this one's, alternately, each in fresh
processes, ``--pairs`` times, and reports per clip both chains' medians and
their ratio in each pair. Set up the other commit once, e.g. the one whose
7.9 ms the 640x360 target of issue 14 was set against::

    git worktree add /tmp/nodeflow-b28dba6 b28dba6
    python3.11 -m venv /tmp/nodeflow-b28dba6/.venv
    /tmp/nodeflow-b28dba6/.venv/bin/pip install -e /tmp/nodeflow-b28dba6
    python benchmarks/bench_speed_against.py --tree /tmp/nodeflow-b28dba6 \\
        --python /tmp/nodeflow-b28dba6/.venv/bin/python --docs

``--pin`` runs both under ``taskset -c 0`` (one core even for an OpenCV
that is not limited to one thread, as before nodeflow.threads).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
from bench_capture_speed import reference_workload_ms
from nodeflow_capture.shared_data import shared_data_dir
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

from nodeflow.threads import limit_threads

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "speed_against.json"


@lru_cache(maxsize=4)
def takes_runs(python: str, tree: Path) -> bool:
    """Whether ``tree``'s capture speed benchmark takes ``--runs`` (asked once per checkout), with a
    clear message where it is missing or ``python`` cannot run it."""
    script = tree / "benchmarks" / "bench_capture_speed.py"
    if not script.is_file():
        raise SystemExit(f"{tree} has no benchmarks/bench_capture_speed.py: is it a nodeflow checkout?")
    usage = subprocess.run([python, str(script), "--help"], cwd=tree, capture_output=True, text=True)
    if usage.returncode:
        raise SystemExit(f"{python} cannot run {script}:\n{usage.stderr.strip()[-2000:]}")
    return "--runs" in usage.stdout


def run_speed_benchmark(python: str, tree: Path, prefix: list[str]) -> dict[str, float]:
    """Chain ms a frame per clip from one run of ``tree``'s capture speed benchmark under ``python``
    (one fresh process a clip where the benchmark takes ``--runs``), given this checkout's shared data
    (``$NODEFLOW_DATA``), so a checkout elsewhere times the real clip too."""
    script = tree / "benchmarks" / "bench_capture_speed.py"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "speed.json"
        command = [*prefix, python, str(script), "--json", str(out),
                   *(["--runs", "1"] if takes_runs(python, tree) else [])]
        data = shared_data_dir()
        env = {**os.environ, **({"NODEFLOW_DATA": str(data)} if data is not None else {})}
        done = subprocess.run(command, cwd=tree, capture_output=True, text=True, env=env)
        if done.returncode:
            raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr.strip()[-2000:]}")
        results = json.loads(out.read_text())
    return {name: float(r["chain_ms_median"]) for name, r in results.items()
            if isinstance(r, dict) and "chain_ms_median" in r}


def summary(pairs: list[dict]) -> dict[str, dict]:
    """Per clip timed by both: each side's median and range over the pairs, and the ratio
    (this code over the other) of each pair."""
    clips = [c for c in pairs[0]["this"] if all(c in p["this"] and c in p["other"] for p in pairs)]
    out = {}
    for clip in clips:
        this = np.array([p["this"][clip] for p in pairs])
        other = np.array([p["other"][clip] for p in pairs])
        ratio = this / other
        out[clip] = {"other_ms": [float(np.median(other)), float(other.min()), float(other.max())],
                     "this_ms": [float(np.median(this)), float(this.min()), float(this.max())],
                     "ratio": [float(np.median(ratio)), float(ratio.min()), float(ratio.max())]}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tree", type=Path, required=True, help="the other commit's checkout")
    parser.add_argument("--python", required=True, help="the Python of the environment it is installed in")
    parser.add_argument("--pairs", type=int, default=4, help="alternations (default 4)")
    parser.add_argument("--pin", action="store_true", help="run both under taskset -c 0")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    args = parser.parse_args()
    tree = args.tree.resolve()
    if args.pin and shutil.which("taskset") is None:
        raise SystemExit("--pin needs taskset (util-linux)")
    prefix = ["taskset", "-c", "0"] if args.pin else []
    commit = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or str(tree)
    pairs = []
    for i in range(args.pairs):
        pair: dict = {}
        for side in ("other", "this") if i % 2 == 0 else ("this", "other"):
            with limit_threads(1):
                pair[f"{side}_workload_ms"] = reference_workload_ms()
            pair[side] = (run_speed_benchmark(args.python, tree, prefix) if side == "other"
                          else run_speed_benchmark(sys.executable, ROOT, prefix))
            print(f"pair {i + 1} {side}: " + ", ".join(f"{c} {ms:.2f}" for c, ms in pair[side].items())
                  + f" ms (workload {pair[f'{side}_workload_ms']:.0f} ms)", flush=True)
        pairs.append(pair)
    results = {"other": commit, "pinned": args.pin, "pairs": pairs, "clips": summary(pairs)}
    for clip, s in results["clips"].items():
        print(f"{clip}: {commit} {s['other_ms'][0]:.2f} ms, this {s['this_ms'][0]:.2f} ms, "
              f"ratio {s['ratio'][0]:.2f} ({s['ratio'][1]:.2f}-{s['ratio'][2]:.2f})")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io)."""
    return {"speed_against": ("performance.md", against_table(results))}


def against_table(results: dict) -> str:
    """The per-clip table: the other commit's chain, this one's, and their ratio, over the pairs."""
    other, n = results["other"], len(results["pairs"])
    workloads = [p[k] for p in results["pairs"] for k in ("other_workload_ms", "this_workload_ms")]
    header = ["clip", f"{other}: chain ms a frame, median (range)", "this code",
              "this / that, median (range)", f"pairs{' (taskset -c 0)' if results['pinned'] else ''}",
              "reference workload ms"]
    rows = [[clip, f"{s['other_ms'][0]:.2f} ({s['other_ms'][1]:.2f}–{s['other_ms'][2]:.2f})",
             f"{s['this_ms'][0]:.2f} ({s['this_ms'][1]:.2f}–{s['this_ms'][2]:.2f})",
             f"{s['ratio'][0]:.2f} ({s['ratio'][1]:.2f}–{s['ratio'][2]:.2f})", n,
             f"{min(workloads):.0f}–{max(workloads):.0f}"]
            for clip, s in results["clips"].items()]
    return markdown_table(header, rows)


if __name__ == "__main__":
    main()
