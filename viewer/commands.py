"""``nodeflow view RUN_DIR``: inspect a run folder in pyvista, interactively or headless.

Registered through the ``nodeflow.commands`` entry point::

    nodeflow view runs/demo                                   # window (needs a display)
    nodeflow view runs/demo --frame 40 --screenshot f40.png   # offscreen, no display needed
    nodeflow view runs/demo --movie view.mp4                  # every frame, offscreen
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from nodeflow_capture.errors import InputError
from nodeflow_capture.io.video import CODEC_DESCRIPTION, VideoFile
from nodeflow_capture.pyvista_backend import has_display, pyvista
from nodeflow_viewer.run_data import load_run

from nodeflow.errors import EXIT_OK, UserError
from nodeflow.outdir import PARTIAL_PREFIX

SCALARS = ("error", "confidence", "visibility", "displacement", "reprojection")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``view`` to the ``nodeflow`` command line."""
    view = sub.add_parser(
        "view", help="inspect a run folder in pyvista (interactive, or --screenshot/--movie)"
    )
    view.add_argument("run_dir", type=Path, help="a folder written by a capture or retarget graph")
    view.add_argument("--frame", type=int, default=0, help="frame to show first / to screenshot")
    view.add_argument("--screenshot", type=Path, help="render --frame offscreen to this PNG and exit")
    view.add_argument("--movie", type=Path, help="render every frame offscreen to this video and exit")
    view.add_argument("--codec", choices=("h264", "vp9", "mp4v"), default="h264", help=CODEC_DESCRIPTION)
    view.add_argument(
        "--scalars", choices=SCALARS, help="colour the capture mesh by this per-vertex quantity"
    )
    view.add_argument(
        "--vertex", type=int, help="vertex whose trajectory the chart shows (default: nose tip)"
    )
    view.add_argument("--panel-size", default="480x400", help="one panel's WIDTHxHEIGHT in px")
    view.add_argument("--fps", type=float, default=None, help="playback rate (default: the run's)")
    view.set_defaults(handler=_view)


def _panel_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--panel-size must be WIDTHxHEIGHT, e.g. 480x400, not '{text}'") from None
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        raise UserError(f"--panel-size {text}: each side must be 64..4096 px")
    return w, h


def _view(args: argparse.Namespace) -> int:
    from nodeflow_viewer.scene import Scene

    headless = args.screenshot is not None or args.movie is not None
    if not headless and not has_display():
        raise UserError(
            "no display for a window: use --screenshot PNG or --movie MP4 (offscreen), or run under xvfb-run"
        )
    run = load_run(args.run_dir)
    for note in run.notes:
        print(f"note: {note}")
    if args.scalars and args.scalars not in run.capture_scalars:
        have = ", ".join(run.capture_scalars) or "none"
        raise UserError(f"{args.run_dir}: the run has no per-vertex '{args.scalars}' (it has: {have})")
    if args.frame < 0 or args.frame >= run.frames:
        raise UserError(f"--frame {args.frame}: the run has frames 0..{run.frames - 1}")
    pv = pyvista(headless)
    smooth = args.movie is None
    size = _panel_size(args.panel_size)
    scene = Scene(pv, run, headless, args.scalars, args.vertex, size, 4 if smooth else 0)
    try:
        if args.screenshot is not None:
            scene.show(args.frame)
            args.screenshot.parent.mkdir(parents=True, exist_ok=True)
            scene.screenshot(str(args.screenshot))
            print(f"wrote {args.screenshot}")
        if args.movie is not None:
            _movie(scene, args.movie, args.fps or run.fps, args.codec)
            print(f"wrote {args.movie}")
        if not headless:
            from nodeflow_viewer.app import run_interactive

            scene.show(args.frame)
            run_interactive(scene, args.fps or run.fps)
    finally:
        scene.close()
        run.close()
    return EXIT_OK


def _movie(scene, path: Path, fps: float, codec: str = "h264") -> None:
    """Render every frame into the video ``path``: written beside it, checked, then renamed into place."""
    from tqdm import tqdm

    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.parent / f"{PARTIAL_PREFIX}{path.name}"
    video = None
    try:
        for t in tqdm(range(scene.run.frames), desc="movie", unit="frame", leave=False):
            scene.show(t)
            image = scene.image()
            if video is None:
                h, w = image.shape[:2]
                try:
                    video = VideoFile(partial, fps, (w, h), codec, str(path))
                except InputError as exc:
                    raise UserError(str(exc)) from exc
            video.write(image)
        if video is not None:
            finished, video = video, None
            try:
                finished.close()
            except OSError as exc:
                raise UserError(str(exc)) from exc
            os.replace(partial, path)
    finally:
        if video is not None:
            video.close(check=False)
        partial.unlink(missing_ok=True)
