"""CameraPair: the source of frames — a video file, an image sequence or a live camera.

``path`` is a video file (anything OpenCV's FFmpeg backend decodes), a glob
pattern of images (``frames/*.png``, sorted by name) or ``camera:N`` for
OpenCV device ``N`` (a live source: frames arrive at the camera's pace and
the flow limiter drops what the graph cannot keep up with). With ``right``
the source is a synchronised pair, frames paired by index and checked by
time; streams of different lengths or frame rates, or whose timestamps
drift more than half a frame apart, are an error naming both.

Each frame is decoded once; its gray image and gradients are computed once,
on first use, and shared by every node (:class:`nodeflow_capture.types.Frame`).
Timestamps are the container's presentation times in microseconds (the
camera clock for a live source).

YAML::

    src:
      type: CameraPair
      params: {path: "${video}"}
"""

from __future__ import annotations

import glob
import itertools
import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from nodeflow_capture.types import FRAME, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.cache import file_token
from nodeflow.errors import UserError
from nodeflow.node import Source
from nodeflow.ports import Output

Decoded = tuple[float, np.ndarray, float]


def _camera_index(path: str) -> int | None:
    if path.startswith("camera:"):
        try:
            return int(path.split(":", 1)[1])
        except ValueError:
            raise UserError(f"'{path}': write camera:N with N the OpenCV device index") from None
    return None


def is_pattern(path: str) -> bool:
    """Whether ``path`` is a glob of images: it has glob characters and names no existing file."""
    return glob.has_magic(path) and not Path(path).exists()


def decode_video(path: str, max_frames: int | None,
                 report: Callable[[str], None] | None = None) -> Iterator[Decoded]:
    """Yield (time in seconds, BGR frame, nominal fps) from a video file or a camera.

    A file that ends before the frame count in its header is told to
    ``report`` with both numbers (a truncated or damaged file, or a header
    that overstates, as some encoders write).
    """
    index = _camera_index(path)
    if index is None and not Path(path).is_file():
        raise UserError(f"video file not found: {path}")
    cap = cv2.VideoCapture(index if index is not None else path)
    if not cap.isOpened():
        what = f"camera {index}" if index is not None else f"video {path}"
        raise UserError(f"cannot open {what} (not a video, unsupported codec or no such device)")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    header = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if index is None else 0
    start = time.monotonic()
    n = 0
    try:
        while max_frames is None or n < max_frames:
            ok, bgr = cap.read()
            if not ok:
                break
            if index is not None:
                t = time.monotonic() - start
            else:
                msec = cap.get(cv2.CAP_PROP_POS_MSEC)
                t = msec / 1000.0 if msec > 0 or n == 0 else n / fps
            yield t, bgr, fps
            n += 1
    finally:
        cap.release()
    if n == 0 and index is None:
        raise UserError(f"no frame could be decoded from {path} (corrupt or empty file)")
    if report is not None and 0 < n < header and (max_frames is None or n < max_frames):
        report(f"video {path}: decoding ended after {n} frames, its header says {header} "
               "(truncated or damaged file, or an overstated header)")


def decode_images(pattern: str, fps: float, max_frames: int | None) -> Iterator[Decoded]:
    """Yield (index / fps, BGR image, fps) for the sorted files matching a glob pattern."""
    files = sorted(glob.glob(pattern))
    if not files:
        raise UserError(f"no image matches {pattern}")
    size = None
    for i, name in enumerate(files[:max_frames]):
        bgr = cv2.imread(name, cv2.IMREAD_COLOR)
        if bgr is None:
            raise UserError(f"cannot read image {name} (corrupt or not an image)")
        if size is None:
            size = bgr.shape[:2]
        elif bgr.shape[:2] != size:
            raise UserError(f"image {name} is {bgr.shape[1]}x{bgr.shape[0]} but the sequence's first, "
                            f"{files[0]}, is {size[1]}x{size[0]}: an image sequence has one size")
        yield i / fps, bgr, fps


def open_stream(path: str, fps: float, max_frames: int | None,
                report: Callable[[str], None] | None = None) -> Iterator[Decoded]:
    """Frames of an image glob, a video file or a camera (see :func:`decode_video`)."""
    if is_pattern(path):
        return decode_images(path, fps, max_frames)
    return decode_video(path, max_frames, report)


def stream_length(path: str, max_frames: int | None) -> int | None:
    """Frames the stream will give, if it can be known without decoding."""
    if is_pattern(path):
        n = len(glob.glob(path))
    elif _camera_index(path) is None and Path(path).is_file():
        cap = cv2.VideoCapture(path)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
        cap.release()
    else:
        return None
    return min(n, max_frames) if max_frames is not None else n


class CameraPair(Source):
    """Frames from a video file, an image sequence or a camera; optionally a synchronised pair."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        path: str = Field(description="video file, image glob (frames/*.png) or camera:N")
        right: str | None = Field(None, description="the right view of a stereo pair (same forms)")
        fps: float = Field(30.0, gt=0, description="frame rate of image sequences, frames/s")
        max_frames: int | None = Field(None, ge=1, description="stop after this many frames")

    frame = Output(FRAME, description="the (left) frame")
    right = Output(FRAME, description="the right frame (stereo pairs only)")

    @property
    def live(self) -> bool:
        return _camera_index(self.params.path) is not None

    def length(self) -> int | None:
        return stream_length(self.params.path, self.params.max_frames)

    def cache_token(self) -> str:
        parts = [file_token(name) for path in filter(None, (self.params.path, self.params.right))
                 for name in (sorted(glob.glob(path)) if is_pattern(path) else [path])]
        return json.dumps(parts)

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        p = self.params
        left = open_stream(p.path, p.fps, p.max_frames, self.run.report.append)
        if p.right is None:
            for i, (t, bgr, fps) in enumerate(left):
                yield round(t * 1e6), {"frame": Frame(i, t, bgr, fps)}
            return
        right = open_stream(p.right, p.fps, p.max_frames, self.run.report.append)
        for i in itertools.count():
            a, b = next(left, None), next(right, None)
            if a is None and b is None:
                return
            if a is None or b is None:
                raise UserError(f"stereo streams cannot be paired: {p.path} and {p.right} have "
                                f"different lengths (paired {i} frames)")
            (t, bgr, fps), (t_r, bgr_r, fps_r) = a, b
            if abs(fps - fps_r) > 0.01 * fps:
                raise UserError(f"stereo streams cannot be paired: {p.path} runs at {fps:g} frames/s but "
                                f"{p.right} at {fps_r:g}")
            if abs(t - t_r) > 0.5 / fps:
                raise UserError(f"stereo streams cannot be paired: at frame {i} {p.path} is at {t:.3f} s but "
                                f"{p.right} at {t_r:.3f} s (more than half a frame apart)")
            yield round(t * 1e6), {"frame": Frame(i, t, bgr, fps), "right": Frame(i, t, bgr_r, fps)}
