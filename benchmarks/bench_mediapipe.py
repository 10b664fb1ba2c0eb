"""MediaPipe FaceMesh's time per frame on the same clip, the speed to approach.

Not a project dependency: run it with a separate environment that has
``mediapipe==0.10.14`` and ``numpy<2`` (its models ship inside the wheel,
nothing is downloaded), pinned to one core as the capture chain runs::

    python -m venv /tmp/mpvenv && /tmp/mpvenv/bin/pip install mediapipe==0.10.14 "numpy<2"
    taskset -c 0 /tmp/mpvenv/bin/python benchmarks/bench_mediapipe.py --docs

FaceMesh in video mode (``static_image_mode=False``: detection on the first
frame, then its landmark model on the tracked region, as a tracker), 468
landmarks, with and without ``refine_landmarks`` (irises). Median and p90 ms a
frame after the first; like bench_capture_speed.py, ``--runs`` fresh processes,
the fastest run's figures and the median over the runs. It imports nothing of this project, so it writes its
JSON and table itself (``benchmarks/results/mediapipe.json``, the
``bench:mediapipe`` table of docs/performance.md); MediaPipe is imported only
where it runs, so the tests can rebuild the table without it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS_JSON = ROOT / "benchmarks" / "results" / "mediapipe.json"
CLIP = ROOT.parent / "shared" / "data" / "video" / "single_face.mp4"


def frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        out.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    cap.release()
    return out


def time_face_mesh(images: list[np.ndarray], refine: bool, repeats: int) -> dict:
    import mediapipe as mp

    per_frame, found = [], 0
    for _ in range(repeats):
        with mp.solutions.face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1,
                                             refine_landmarks=refine) as mesh:
            for i, rgb in enumerate(images):
                t0 = time.perf_counter()
                result = mesh.process(rgb)
                if i:
                    per_frame.append(1000 * (time.perf_counter() - t0))
                found += result.multi_face_landmarks is not None
    return {"ms_median": float(np.median(per_frame)), "ms_p90": float(np.percentile(per_frame, 90)),
            "frames_with_a_face": found / repeats, "frames": len(images)}


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io; the layout of results_io.markdown_table)."""
    rows = [f"| {label} | {r['ms_median']:.2f} ({r['ms_p90']:.2f}) | {r['ms_median_of_runs']:.2f} "
            f"({r['runs']} runs) | {r['frames_with_a_face']:.0f} of {r['frames']} |"
            for label, r in results["runs"].items()]
    head = (f"| MediaPipe {results['version']} FaceMesh on `{results['clip']}`, one core | ms a frame median "
            "(p90), the fastest run | median of the runs | frames with a face |")
    return {"mediapipe": ("performance.md", "\n".join([head, "|---|---|---|---|", *rows]))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clip", type=Path, default=CLIP)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--runs", type=int, default=5, help="fresh processes (default 5)")
    parser.add_argument("--docs", action="store_true", help=f"write {RESULTS_JSON.name} and the docs table")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    images = frames(args.clip)
    if args.child:
        print(json.dumps({"468 landmarks": time_face_mesh(images, False, args.repeats),
                          "478 landmarks (refine_landmarks: irises)":
                              time_face_mesh(images, True, args.repeats)}))
        return
    command = [sys.executable, __file__, "--child", "--clip", str(args.clip), "--repeats", str(args.repeats)]
    every = [json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout
                        .strip().splitlines()[-1]) for _ in range(args.runs)]
    import mediapipe as mp

    size = f"{images[0].shape[1]}x{images[0].shape[0]}"
    results = {"version": mp.__version__, "clip": f"{args.clip.name} {size}",
               "runs": {}}
    for label in every[0]:
        runs = [e[label] for e in every]
        results["runs"][label] = {**min(runs, key=lambda r: r["ms_median"]), "runs": len(runs),
                                  "ms_median_of_runs": float(np.median([r["ms_median"] for r in runs]))}
    for label, r in results["runs"].items():
        print(f"FaceMesh {label}: {r['ms_median']:.2f} ms a frame (p90 {r['ms_p90']:.2f}), "
              f"{r['frames_with_a_face']:.0f} of {r['frames']} frames with a face")
    if args.docs:
        RESULTS_JSON.write_text(json.dumps(results, indent=1))
        print(f"wrote {RESULTS_JSON}")
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from results_io import write_doc_tables  # results_io needs only the standard library

        write_doc_tables(doc_tables(results))


if __name__ == "__main__":
    main()
