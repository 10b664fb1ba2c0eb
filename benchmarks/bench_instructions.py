"""Instructions a frame of the capture chain executes, counted by valgrind's callgrind.

The per-frame times of ``bench_capture_speed.py`` move by up to 2x with this
shared machine's load; an instruction count does not move at all, so two
checkouts (or two versions of one change) compare exactly, whatever the
machine is doing. It is a proxy for time, not time: a memory-bound step costs
more time per instruction than arithmetic does.

What is counted: ``graphs/capture2d.yaml`` without its writers (the source,
ASMInit, the capture chain and LandmarkFusion where the graph has it) on the
first frames of ``single_face.mp4``, stored as BMP images (their reading costs
next to nothing, unlike a video decoder). Two runs — of 2 frames and of
``2 + --frames`` frames — are counted at once, one per core; their
difference over ``--frames`` is the chain's instructions a frame, start-up and
the first frame's work (detection, meshing, factorisation) left out.

    python benchmarks/bench_instructions.py [--root CHECKOUT | -s NODE.PARAM=VALUE ...] [--json OUT.json]

Needs ``valgrind`` (Debian: ``apt-get install valgrind``); a run takes a few
minutes.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import yaml
from nodeflow_capture.shared_data import shared_data_dir
from results_io import RESULTS, write_results

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = RESULTS / "instructions.json"
KEPT_NODES = ("src", "init", "capture", "fusion")
RUNNER = """
import sys, tempfile
from pathlib import Path
from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from nodeflow.threads import limit_threads
with limit_threads(1), tempfile.TemporaryDirectory() as out:
    graph = load_graph(Path(sys.argv[1]), {"video": sys.argv[2]}, sys.argv[3:], out, allow_any_include=True)
    outcome = run_graph(graph, out, progress=False)
    if outcome.status != "ok":
        raise SystemExit(outcome.error)
"""


def chain_graph(root: Path, folder: Path) -> Path:
    """``root``'s capture2d graph without its writers, written to ``folder``; its path."""
    source = root / "graphs" / "capture2d.yaml"
    graph = yaml.safe_load(source.read_text())
    graph["nodes"] = {name: node for name, node in graph["nodes"].items() if name in KEPT_NODES}
    for node in graph["nodes"].values():
        if "include" in node:
            node["include"] = str(source.parent / node["include"])
    graph["outputs"] = {name: ref for name, ref in graph.get("outputs", {}).items()
                        if ref.split(".")[0] in graph["nodes"]}
    path = folder / "chain.yaml"
    path.write_text(yaml.safe_dump(graph, sort_keys=False))
    return path


def write_frames(video: Path, count: int, folder: Path) -> str:
    """The first ``count`` frames of ``video`` as BMP files in ``folder``; their glob."""
    folder.mkdir(parents=True)
    capture = cv2.VideoCapture(str(video))
    for i in range(count):
        ok, image = capture.read()
        if not ok:
            raise SystemExit(f"{video} has fewer than {count} frames")
        cv2.imwrite(str(folder / f"frame_{i:04d}.bmp"), image)
    capture.release()
    return str(folder / "frame_*.bmp")


def environment(root: Path, folder: Path) -> dict[str, str]:
    """One thread everywhere, a fixed hash seed, and ``root``'s ``nodes`` imported as the face package."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PYTHONHASHSEED": "0"}
    if root.resolve() != ROOT:
        package = folder / "path"
        package.mkdir()
        (package / "nodeflow_capture").symlink_to(root.resolve() / "nodes")
        env["PYTHONPATH"] = str(package)
    return env


def counted(graph: Path, frames: str, overrides: list[str], env: dict[str, str], folder: Path,
            name: str) -> subprocess.Popen:
    """A callgrind run of the chain on ``frames`` with parameter ``overrides`` (started, not waited for)."""
    script = folder / "runner.py"
    script.write_text(RUNNER)
    log = (folder / f"{name}.log").open("w")
    return subprocess.Popen(["valgrind", "--tool=callgrind", f"--callgrind-out-file={folder / name}.out",
                             sys.executable, str(script), str(graph), frames, *overrides],
                            env=env, cwd=folder, stdout=log, stderr=subprocess.STDOUT)


def instructions(log: Path) -> int:
    """The instruction count callgrind reported in ``log``."""
    found = re.search(r"Collected\s*:\s*([\d,]+)", log.read_text())
    if found is None:
        raise SystemExit(f"callgrind gave no count; its log:\n{log.read_text()[-2000:]}")
    return int(found.group(1).replace(",", ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=ROOT, help="checkout to count (default: this one)")
    parser.add_argument("--frames", type=int, default=20, help="tracked frames counted (default 20)")
    parser.add_argument("-s", "--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="a parameter override, as nodeflow run's -s (e.g. capture/lk.iterations=10)")
    parser.add_argument("--json", type=Path, help=f"write the figures here (default for this checkout: "
                        f"benchmarks/results/{RESULTS_JSON.name})")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (Debian: apt-get install valgrind)")
    data = shared_data_dir()
    if data is None:
        raise SystemExit("the shared data is not found (set NODEFLOW_DATA or place it at ../shared/data)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        graph = chain_graph(args.root, folder)
        env = environment(args.root, folder)
        video = data / "video" / "single_face.mp4"
        short = write_frames(video, 2, folder / "short")
        long = write_frames(video, 2 + args.frames, folder / "long")
        runs = {"short": counted(graph, short, args.set, env, folder, "short"),
                "long": counted(graph, long, args.set, env, folder, "long")}
        for name, run in runs.items():
            if run.wait() != 0:
                log = (folder / f"{name}.log").read_text()
                raise SystemExit(f"the {name} run failed; its log:\n{log[-2000:]}")
        counts = {name: instructions(folder / f"{name}.log") for name in runs}
    per_frame = (counts["long"] - counts["short"]) / args.frames
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=args.root, capture_output=True,
                            text=True).stdout.strip()
    results = {"checkout": str(args.root.resolve()), "commit": commit, "overrides": args.set,
               "frames": args.frames,
               "instructions_2_frames": counts["short"],
               f"instructions_{2 + args.frames}_frames": counts["long"],
               "instructions_per_frame": per_frame}
    print(f"{args.root} ({commit}{', ' + ' '.join(args.set) if args.set else ''}): "
          f"{per_frame / 1e6:.2f} M instructions a frame (callgrind, {args.frames} frames of "
          "single_face.mp4)")
    default = RESULTS_JSON if args.root.resolve() == ROOT and not args.set else None
    write_results(args.json or default, results)


if __name__ == "__main__":
    main()
