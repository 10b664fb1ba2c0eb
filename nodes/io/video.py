"""Writing frames out: an MP4 opened on the first frame, and numbered PNG frames on request."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from nodeflow.node import RunContext
from nodes.errors import InputError


class FrameWriter:
    """MP4 (``video``) and/or PNG frames (``frames_dir``/frame_00000.png) of BGR images, both optional.

    The video is checked when closed: a file that cannot be read back with
    every frame (a full disk, a file-size limit: OpenCV's writer reports
    neither) raises ``OSError`` naming it, so the run fails instead of
    leaving an unplayable file.
    """

    def __init__(self, run: RunContext, video: str | None, frames_dir: str | None = None):
        self.run, self.video_name, self.frames_dir = run, video, frames_dir
        self._video: cv2.VideoWriter | None = None
        self._path: Path | None = None
        self._frames = 0

    def write(self, image: np.ndarray, index: int, fps: float) -> None:
        if self.video_name:
            if self._video is None:
                h, w = image.shape[:2]
                self._path = self.run.output_path(self.video_name)
                self._video = cv2.VideoWriter(str(self._path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                if not self._video.isOpened():
                    raise InputError(f"cannot open {self.video_name} for writing an MP4")
            self._video.write(image)
            self._frames += 1
        if self.frames_dir:
            name = Path(self.frames_dir) / f"frame_{index:05d}.png"
            if not cv2.imwrite(str(self.run.output_path(name)), image):
                raise OSError(f"{name}: the image could not be written")

    def close(self) -> None:
        if self._video is None:
            return
        self._video.release()
        self._video = None
        check_video(self._path, self._frames, self.video_name)


def check_video(path: Path, frames: int, name: str) -> None:
    """Raise ``OSError`` unless the video at ``path`` opens and holds ``frames`` frames."""
    capture = cv2.VideoCapture(str(path))
    try:
        found = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else -1
    finally:
        capture.release()
    if found != frames:
        state = "cannot be read back" if found < 0 else f"holds {found} frames"
        raise OSError(f"{name}: the video {state} after {frames} were written "
                      "(disk full or a file-size limit?)")
