"""The viewer on a long run: time to open a 1,000-frame run, and the cost of showing one frame.

A run folder like the demo's is written once (``capture.npz`` with a
300-vertex mesh, ``target3d.npz`` with the 5,146-vertex head, ``source.mp4``
640x480 and ``cartoon.mp4`` 512x512, 1,000 frames). Then, offscreen:

* open: ``load_run`` + building the scene + the first rendered image, from
  a fresh process (pyvista's import included);
* per frame: ``Scene.show(t)`` (new points, scalars, video frames, chart
  marker — the viewer's own work) and the render, while playing
  (sequential frames) and while scrubbing (random frames, which seek in the
  videos). Rendering here is software OpenGL (Mesa llvmpipe, no GPU), so
  the render figure is this machine's, not the viewer's.

    python benchmarks/bench_viewer.py --json benchmarks/results/viewer.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.face_images import ASTRONAUT, shipped_image
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.cartoon import cartoon_face
from nodeflow_capture.retarget.head3d import stylised_head
from results_io import RESULTS, markdown_table, write_doc_tables, write_results

ASTRONAUT_68 = Path(__file__).resolve().parents[1] / "nodes" / "data" / "astronaut_68.json"


def write_run(folder: Path, frames: int) -> None:
    """A run folder with every file the viewer reads, ``frames`` long."""
    markup = load_markup("capture44")
    landmarks = read_landmarks(ASTRONAUT_68)
    mesh = build_mesh(markup.select(landmarks), markup, 300)
    t = np.arange(frames)[:, None, None]
    wobble = np.concatenate([3 * np.sin(t / 15.0), 2 * np.cos(t / 11.0)], axis=2)
    vertices = (mesh.vertices[None] + wobble).astype(np.float32)
    rng = np.random.default_rng(0)
    np.savez_compressed(
        folder / "capture.npz",
        vertices=vertices,
        triangles=mesh.triangles,
        feature_index=mesh.feature_index,
        feature_points=vertices[:, mesh.feature_index],
        valid=np.ones(frames, bool),
        frame_index=np.arange(frames),
        time_s=np.arange(frames) / 30.0,
        vertex_error=np.abs(rng.normal(0, 0.1, vertices.shape[:2])).astype(np.float32),
    )
    head, triangles, _, colours = stylised_head(5000)
    moved = head[None] + 2.0 * np.sin(np.arange(frames) / 20.0)[:, None, None] * (head[None] / 70.0)
    np.savez_compressed(
        folder / "target3d.npz",
        vertices=moved.astype(np.float32),
        rest=head,
        triangles=triangles,
        colours=colours,
        valid=np.ones(frames, bool),
        frame_index=np.arange(frames),
        time_s=np.arange(frames) / 30.0,
    )
    photo = cv2.resize(shipped_image(ASTRONAUT), (640, 480))
    cartoon, _ = cartoon_face(512)
    for name, base, size in (("source.mp4", photo, (640, 480)), ("cartoon.mp4", cartoon, (512, 512))):
        writer = cv2.VideoWriter(str(folder / name), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, size)
        for k in range(frames):
            image = base.copy()
            cv2.circle(image, (size[0] // 2 + int(40 * np.sin(k / 9)), size[1] // 2), 30, (40, 40, 200), -1)
            writer.write(image)
        writer.release()


RESULTS_JSON = RESULTS / "viewer.json"
OPEN = """
import json, sys, time
t0 = time.perf_counter()
from nodeflow_capture.pyvista_backend import pyvista
from nodeflow_viewer.run_data import load_run
from nodeflow_viewer.scene import Scene
run = load_run(sys.argv[1])
t1 = time.perf_counter()
scene = Scene(pyvista(True), run, True, scalars="error")
scene.image()
t2 = time.perf_counter()
print(json.dumps({"load_s": t1 - t0, "scene_and_first_image_s": t2 - t1, "open_s": t2 - t0}))
"""


def per_frame(folder: Path, frames: int, multi_samples: int) -> dict:
    from nodeflow_capture.pyvista_backend import pyvista
    from nodeflow_viewer.run_data import load_run
    from nodeflow_viewer.scene import Scene

    run = load_run(folder)
    scene = Scene(pyvista(True), run, True, scalars="error", multi_samples=multi_samples)
    scene.image()
    out = {}
    rng = np.random.default_rng(1)
    for mode, order in (("play", np.arange(1, 121)), ("scrub", rng.integers(0, frames, 120))):
        update, render = [], []
        for t in order:
            a = time.perf_counter()
            scene.show(int(t))
            b = time.perf_counter()
            scene.plotter.render()
            c = time.perf_counter()
            update.append(1000 * (b - a))
            render.append(1000 * (c - b))
        out[mode] = {
            "update_median_ms": float(np.median(update)),
            "update_p95_ms": float(np.percentile(update, 95)),
            "render_median_ms": float(np.median(render)),
            "render_p95_ms": float(np.percentile(render, 95)),
        }
    scene.close()
    run.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--docs", action="store_true",
                        help=f"also write {RESULTS_JSON.name} and its table in docs/performance.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_run(folder, args.frames)
        command = [sys.executable, "-c", OPEN, str(folder)]
        opened = [
            json.loads(
                subprocess.run(command, capture_output=True, text=True, check=True)
                .stdout.strip()
                .splitlines()[-1]
            )
            for _ in range(3)
        ]
        results = {
            "frames": args.frames,
            "open_s": {k: float(np.median([o[k] for o in opened])) for k in opened[0]},
            "msaa4": per_frame(folder, args.frames, 4),
            "no_msaa": per_frame(folder, args.frames, 0),
        }
    o = results["open_s"]
    print(
        f"open a {args.frames}-frame run: {o['open_s']:.2f} s (load {o['load_s']:.2f} s, scene and first "
        f"image {o['scene_and_first_image_s']:.2f} s; median of 3 fresh processes)"
    )
    for aa in ("msaa4", "no_msaa"):
        for mode in ("play", "scrub"):
            r = results[aa][mode]
            print(
                f"{aa:7} {mode:5}: viewer update {r['update_median_ms']:.1f} ms "
                f"(p95 {r['update_p95_ms']:.1f}), "
                f"render {r['render_median_ms']:.1f} ms (p95 {r['render_p95_ms']:.1f}) per frame"
            )
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's table in docs/ (see results_io)."""
    o = results["open_s"]
    rows = [[f"open a {results['frames']:,}-frame run (median of 3 fresh processes, pyvista's import "
             f"included; target < 3 s)", f"{o['open_s']:.2f} s", ""]]
    for mode, label in (("play", "playing"), ("scrub", "scrubbing (random frames)")):
        a, b = results["msaa4"][mode], results["no_msaa"][mode]
        rows.append([f"the viewer's own work per frame, {label}", f"{a['update_median_ms']:.1f} ms",
                     f"{b['update_median_ms']:.1f} ms"])
        rows.append([f"software OpenGL render per frame, {label}", f"{a['render_median_ms']:.0f} ms",
                     f"{b['render_median_ms']:.0f} ms"])
    return {"viewer": ("performance.md", markdown_table(["figure", "4x anti-aliasing", "none"], rows))}


if __name__ == "__main__":
    main()
