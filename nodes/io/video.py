"""Writing frames out: videos that play in a browser, and numbered PNG frames on request.

Videos are encoded with PyAV (FFmpeg's libraries, in its wheels): H.264 in
MP4 by default — yuv420p, what browsers, slide tools and chat apps play —
or VP9 in WebM (``codec: vp9``), or OpenCV's MPEG-4 Part 2 (``codec: mp4v``,
which browsers refuse; for old tools only). H.264 and yuv420p need even
sizes: an odd width or height is padded by repeating the last column or row.
A video is read back when closed: one that does not hold every frame (a full
disk, a file-size limit) raises ``OSError`` naming it.
"""

from __future__ import annotations

import contextlib
from fractions import Fraction
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from nodeflow_capture.errors import InputError

from nodeflow.node import RunContext

Codec = Literal["h264", "vp9", "mp4v"]
ENCODERS = {"h264": "libx264", "vp9": "libvpx-vp9"}
SUFFIXES = {"h264": (".mp4", ".mov", ".mkv"), "vp9": (".webm", ".mkv"), "mp4v": (".mp4", ".avi", ".mov")}
CODEC_DESCRIPTION = ("video codec: h264 (MP4 that browsers play), vp9 (WebM) or mp4v "
                     "(OpenCV's MPEG-4 Part 2, browsers refuse it)")


def even(image: np.ndarray) -> np.ndarray:
    """``image`` (H, W, 3) with an odd width or height padded by repeating its last column / row."""
    h, w = image.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return image
    return cv2.copyMakeBorder(image, 0, h % 2, 0, w % 2, cv2.BORDER_REPLICATE)


class VideoFile:
    """One video file being written, frame by frame (BGR uint8 images of one size).

    Parameters
    ----------
    path : Path
        The file; its suffix must suit the codec (``.mp4`` for h264 and mp4v, ``.webm`` for vp9).
    fps : float
        Frame rate, frames/s.
    size : (int, int)
        Width and height of the frames, px (padded to even for h264 / vp9).
    codec : {"h264", "vp9", "mp4v"}
    name : str
        How messages call the file (its name in the run folder).
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int], codec: Codec = "h264",
                 name: str | None = None):
        self.path, self.codec, self.name = Path(path), codec, name or Path(path).name
        self.frames = 0
        suffix = Path(self.name).suffix.lower()
        if suffix not in SUFFIXES[codec]:
            raise InputError(f"{self.name}: codec {codec} is written as {' or '.join(SUFFIXES[codec])}, "
                             f"not {suffix or 'a file without suffix'}")
        self.size = (size[0] + size[0] % 2, size[1] + size[1] % 2) if codec != "mp4v" else tuple(size)
        self._cv: cv2.VideoWriter | None = None
        self._container = None
        if codec == "mp4v":
            self._cv = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), fps, tuple(size))
            if not self._cv.isOpened():
                raise InputError(f"cannot open {self.name} for writing an MP4")
            return
        import av

        try:
            self._container = av.open(str(self.path), mode="w")
        except OSError as exc:
            raise OSError(f"{self.name}: cannot be created ({exc})") from exc
        rate = Fraction(fps).limit_denominator(1001) if fps > 0 else Fraction(30)
        stream = self._container.add_stream(ENCODERS[codec], rate=rate)
        stream.width, stream.height = self.size
        stream.pix_fmt = "yuv420p"
        stream.options = ({"crf": "20", "preset": "veryfast", "movflags": "+faststart"} if codec == "h264"
                          else {"crf": "32", "b": "0", "deadline": "realtime", "cpu-used": "8"})
        self._stream = stream

    def write(self, image: np.ndarray) -> None:
        """Append one BGR uint8 frame (H, W, 3) of the size given at the start."""
        if self._cv is not None:
            self._cv.write(image)
        else:
            import av

            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(even(image)), format="bgr24")
            try:
                for packet in self._stream.encode(frame):
                    self._container.mux(packet)
            except (av.error.FFmpegError, OSError) as exc:
                raise OSError(f"{self.name}: writing frame {self.frames} failed ({exc})") from exc
        self.frames += 1

    def close(self, check: bool = True) -> None:
        """Finish the file (flush the encoder) and, with ``check``, read it back."""
        if self._cv is not None:
            self._cv.release()
            self._cv = None
        elif self._container is not None:
            import av

            container, self._container = self._container, None
            try:
                for packet in self._stream.encode(None):
                    container.mux(packet)
                container.close()
            except (av.error.FFmpegError, OSError) as exc:
                with contextlib.suppress(av.error.FFmpegError, OSError):
                    container.close()
                raise OSError(f"{self.name}: finishing the video failed ({exc})") from exc
        if check:
            check_video(self.path, self.frames, self.name)


class FrameWriter:
    """A video (``video``) and/or PNG frames (``frames_dir``/frame_00000.png) of BGR images, both optional.

    The video is opened on the first frame (its size and rate) and checked
    when closed (see :class:`VideoFile`).
    """

    def __init__(self, run: RunContext, video: str | None, frames_dir: str | None = None,
                 codec: Codec = "h264"):
        self.run, self.video_name, self.frames_dir, self.codec = run, video, frames_dir, codec
        self._video: VideoFile | None = None

    def write(self, image: np.ndarray, index: int, fps: float) -> None:
        if self.video_name:
            if self._video is None:
                h, w = image.shape[:2]
                self._video = VideoFile(self.run.output_path(self.video_name), fps, (w, h), self.codec,
                                        self.video_name)
            self._video.write(image)
        if self.frames_dir:
            name = Path(self.frames_dir) / f"frame_{index:05d}.png"
            if not cv2.imwrite(str(self.run.output_path(name)), image):
                raise OSError(f"{name}: the image could not be written")

    def close(self) -> None:
        if self._video is None:
            return
        video, self._video = self._video, None
        video.close()


def check_video(path: Path, frames: int, name: str) -> None:
    """Raise ``OSError`` unless the video at ``path`` opens and holds ``frames`` frames (packets counted)."""
    import av

    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            found = sum(1 for packet in container.demux(stream) if packet.size)
    except (av.error.FFmpegError, IndexError, OSError):
        found = -1
    if found != frames:
        state = "cannot be read back" if found < 0 else f"holds {found} frames"
        raise OSError(f"{name}: the video {state} after {frames} were written "
                      "(disk full or a file-size limit?)")
