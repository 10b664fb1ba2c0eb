"""A sweep's ablation tables and plots, regenerated and put where the docs show them.

Runs ``nodeflow ablate SWEEP`` (finished runs are re-used; ``--force`` after a
code change), copies its ``results.md/.csv/.json`` to
``benchmarks/results/<sweep>_sweep/`` and its plots to
``docs/<sweep>_sweep_<plot>.png``, and with ``--docs`` writes each clip kind's
table into ``docs/accuracy.md`` between the ``bench:<sweep>_sweep_<kind>``
markers (the kind's name in lower case, non-alphanumerics as ``_``).

    python benchmarks/bench_sweep.py graphs/ablations/capture_sweep.yaml --executor dask --docs
    python benchmarks/bench_sweep.py graphs/ablations/stereo_sweep.yaml --executor dask --docs
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
from pathlib import Path

from results_io import DOCS, RESULTS, write_doc_tables

from nodeflow.cli import main as nodeflow_main
from nodeflow.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[1]
PLOTS = ("error_curves.png", "error_over_time.png", "time_per_node.png")
SWEEPS = ("capture", "stereo")  # the sweeps whose tables docs/accuracy.md shows


def load_results() -> dict:
    """The kept reports of :data:`SWEEPS`: sweep name -> its ``results.json``."""
    return {name: json.loads((RESULTS / f"{name}_sweep" / "results.json").read_text()) for name in SWEEPS}


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """Every clip kind's table of every sweep in ``results`` (see results_io)."""
    return {marker_name(name, kind): ("accuracy.md", table)
            for name, report in results.items() for kind, table in report["tables"].items()}


def marker_name(sweep: str, kind: str) -> str:
    """The bench marker of one clip kind's table: ``capture_sweep_2d_synthetic``."""
    return f"{sweep}_sweep_" + "_".join(filter(None, re.split(r"[^a-z0-9]+", kind.lower())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("-o", "--out", type=Path, help="the sweep's run folder (default runs/ablate/<sweep>)")
    parser.add_argument("--executor", choices=("local", "dask"), default="local")
    parser.add_argument("--workers", type=int)
    parser.add_argument("--force", action="store_true", help="re-run finished runs")
    parser.add_argument("--docs", action="store_true", help="also rewrite its tables in docs/accuracy.md")
    args = parser.parse_args()
    name = load_sweep(args.sweep).spec.sweep
    out = args.out or ROOT / "runs" / "ablate" / name
    argv = ["ablate", str(args.sweep), "-o", str(out), "--executor", args.executor]
    argv += ["--workers", str(args.workers)] * (args.workers is not None) + ["--force"] * args.force
    code = nodeflow_main(argv)
    if code != 0:
        raise SystemExit(f"nodeflow ablate exited with {code}; nothing copied")
    kept = RESULTS / f"{name}_sweep"
    kept.mkdir(parents=True, exist_ok=True)
    for file in ("results.md", "results.csv", "results.json"):
        shutil.copyfile(out / file, kept / file)
    for plot in PLOTS:
        if (out / plot).is_file():
            shutil.copyfile(out / plot, DOCS / f"{name}_sweep_{plot}")
            print(f"wrote {DOCS / f'{name}_sweep_{plot}'}")
    print(f"copied the report to {kept}")
    if args.docs:
        write_doc_tables(doc_tables({name: json.loads((kept / "results.json").read_text())}))


if __name__ == "__main__":
    main()
