"""Import time of every node module and the demo's start-up, each in fresh processes.

Per node module of ``nodeflow_capture.catalog``: the wall time of ``python -c "import
MODULE"`` minus that of an empty interpreter, median of ``--repeat`` fresh
processes after one that writes the bytecode caches (as an installed package
has them), and which of the project's libraries it loads. The demo's
start-up: ``nodeflow validate graphs/demo.yaml`` (import, registry, graph
load and checks) in a fresh process. ``--root`` runs the same measurements on
another checkout of the project (e.g. an earlier commit, for before/after).

    python benchmarks/bench_imports.py --docs [--root OTHER_CHECKOUT --json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "imports.json"
BEFORE_JSON = RESULTS / "imports_before.json"  # measured on the checkout before node modules were split
LIBRARIES = ("asm", "retarget", "stereo", "matplotlib", "pyvista")
PACKAGES = ("nodeflow_capture", "nodes")  # the face package's import name now, and before it had its own


def _environment(root: Path) -> dict[str, str]:
    """This environment with ``root`` first on the import path and bytecode caching on (as installed)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPATH": str(root)}


def _wall(code: list[str], root: Path, repeat: int) -> float:
    """Median wall time (ms) of a command run in ``root`` with ``root`` first on the import path."""
    env = _environment(root)
    subprocess.run(code, cwd=root, env=env, check=True, capture_output=True)  # writes the bytecode caches
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(code, cwd=root, env=env, check=True, capture_output=True)
        times.append(1000 * (time.perf_counter() - t0))
    return float(np.median(times))


def node_modules(root: Path) -> list[str]:
    """The modules the catalog imports node classes from (``from nodeflow_capture.x import Y`` lines)."""
    text = (root / "nodes" / "catalog.py").read_text()
    return sorted({line.split()[1] for line in text.splitlines()
                   if line.startswith(tuple(f"from {package}." for package in PACKAGES))})


def loaded_libraries(module: str, root: Path) -> list[str]:
    """Which of :data:`LIBRARIES` importing ``module`` loads."""
    code = (f"import sys, json; import {module}; "
            f"print(json.dumps(sorted({{m.split('.')[1] if m.split('.')[0] in {PACKAGES!r} and '.' in m "
            f"else m.split('.')[0] for m in sys.modules}})))")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, env=_environment(root),
                         check=True, capture_output=True, text=True).stdout
    names = set(json.loads(out))
    return [lib for lib in LIBRARIES if lib in names]


def measure(root: Path, repeat: int) -> dict:
    empty = _wall([sys.executable, "-c", "pass"], root, repeat)
    modules = {}
    for module in node_modules(root):
        ms = _wall([sys.executable, "-c", f"import {module}"], root, repeat) - empty
        modules[module] = {"import_ms": round(ms, 1), "loads": loaded_libraries(module, root)}
        print(f"{module:28s} {ms:7.1f} ms  {' '.join(modules[module]['loads'])}")
    startup = _wall([sys.executable, "-m", "nodeflow.cli", "validate", "graphs/demo.yaml"], root, repeat)
    print(f"demo start-up (nodeflow validate graphs/demo.yaml): {startup:.0f} ms; "
          f"empty interpreter {empty:.0f} ms")
    return {"root": str(root), "empty_interpreter_ms": round(empty, 1), "demo_startup_ms": round(startup, 1),
            "modules": modules}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--root", type=Path, default=ROOT, help="checkout to measure (default: this one)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    args = parser.parse_args()
    if args.docs and args.root.resolve() != ROOT:
        parser.error("--docs describes this checkout; leave --root out")
    results = measure(args.root.resolve(), args.repeat)
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io), beside the earlier checkout's figures."""
    import json

    before = json.loads(BEFORE_JSON.read_text()) if BEFORE_JSON.is_file() else {"modules": {}}
    earlier = {name.rsplit(".", 1)[-1]: r for name, r in before["modules"].items()}
    rows = []
    for name, r in results["modules"].items():
        old = earlier.get(name.rsplit(".", 1)[-1])
        rows.append([f"`{name}`", f"{r['import_ms']:.0f}", ", ".join(r["loads"]) or "—",
                     "" if old is None else f"{old['import_ms']:.0f} ({', '.join(old['loads']) or '—'})"])
    rows.append(["the demo's start-up (`nodeflow validate graphs/demo.yaml`)",
                 f"{results['demo_startup_ms']:.0f}",
                 "", f"{before['demo_startup_ms']:.0f}" if "demo_startup_ms" in before else ""])
    header = ["module", "import ms", "loads",
              f"before the split: ms (loads), `{BEFORE_JSON.name}`, measured on another day"]
    table = markdown_table(header, rows)
    return {"imports": ("performance.md", table)}


if __name__ == "__main__":
    main()
