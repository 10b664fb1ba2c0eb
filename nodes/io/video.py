"""Writing frames out: an MP4 opened on the first frame, and numbered PNG frames on request."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from nodeflow.node import RunContext
from nodes.errors import InputError


class FrameWriter:
    """MP4 (``video``) and/or PNG frames (``frames_dir``/frame_00000.png) of BGR images, both optional."""

    def __init__(self, run: RunContext, video: str | None, frames_dir: str | None = None):
        self.run, self.video_name, self.frames_dir = run, video, frames_dir
        self._video: cv2.VideoWriter | None = None
        self._folder: Path | None = None

    def write(self, image: np.ndarray, index: int, fps: float) -> None:
        if self.video_name:
            if self._video is None:
                h, w = image.shape[:2]
                path = self.run.output_path(self.video_name)
                self._video = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                if not self._video.isOpened():
                    raise InputError(f"cannot open {path} for writing an MP4")
            self._video.write(image)
        if self.frames_dir:
            if self._folder is None:
                self._folder = self.run.output_path(Path(self.frames_dir) / "frame_00000.png").parent
            cv2.imwrite(str(self._folder / f"frame_{index:05d}.png"), image)

    def close(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None
