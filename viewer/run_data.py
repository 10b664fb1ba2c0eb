"""What a run folder holds, found and loaded once: the arrays in memory, the videos read on demand.

A run folder written by the capture / retarget graphs may hold
``capture.npz`` (2D mesh per frame, per-vertex errors, feature confidence;
``vertices3d`` and ``reprojection_error`` for stereo), ``retarget.npz``,
``target3d.npz`` (the deformed 3D target), ``source.mp4`` (the input frames;
else the video named in ``manifest.json``, else ``overlay.mp4``) and
``cartoon.mp4``. Arrays are loaded when the run opens; video frames are
decoded when asked for, sequentially when playing, by seeking when
scrubbing, and the most recent ones are kept.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.run_folder import (
    CAPTURE_NPZ,
    CARTOON_MP4,
    MANIFEST_JSON,
    OVERLAY_MP4,
    RETARGET_NPZ,
    SOURCE_MP4,
    TARGET3D_NPZ,
)
from nodeflow_capture.io.run_folder import CaptureKeys as K

KNOWN = (CAPTURE_NPZ, RETARGET_NPZ, TARGET3D_NPZ)


class VideoFrames:
    """Random access to the frames of a video file, with a small cache of decoded frames."""

    def __init__(self, path: Path, cache: int = 48):
        self.path = path
        self._capture = cv2.VideoCapture(str(path))
        if not self._capture.isOpened():
            raise InputError(f"{path}: cannot open the video")
        self.count = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT))
        self.size = (
            int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
            int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
        )
        self._next = 0
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._limit = cache

    def __getitem__(self, index: int) -> np.ndarray | None:
        """(H, W, 3) uint8 BGR frame ``index``, or None past the end."""
        if index in self._cache:
            self._cache.move_to_end(index)
            return self._cache[index]
        if index < 0 or index >= max(self.count, 1):
            return None
        if index != self._next:
            self._capture.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, image = self._capture.read()
        self._next = index + 1
        if not ok:
            return None
        self._cache[index] = image
        if len(self._cache) > self._limit:
            self._cache.popitem(last=False)
        return image

    def close(self) -> None:
        self._capture.release()


@dataclass
class RunData:
    """The contents of one run folder.

    Attributes
    ----------
    folder : Path
    frames : int
        T, the number of frames of the run.
    fps : float
    capture, retarget, target3d : dict of str to ndarray or None
        The arrays of ``capture.npz``, ``retarget.npz``, ``target3d.npz``.
    source, cartoon : VideoFrames or None
    source_note : str
        Which video the capture panel shows.
    """

    folder: Path
    frames: int
    fps: float
    capture: dict | None = None
    retarget: dict | None = None
    target3d: dict | None = None
    source: VideoFrames | None = None
    cartoon: VideoFrames | None = None
    source_note: str = ""
    source_is_input: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def valid(self) -> np.ndarray:
        """(T,) whether each frame has a face."""
        for arrays in (self.capture, self.target3d, self.retarget):
            if arrays is not None:
                return np.asarray(arrays[K.VALID], bool)
        return np.zeros(self.frames, bool)

    @property
    def first_valid(self) -> int | None:
        """The first frame with a face, or None."""
        frames = np.flatnonzero(self.valid)
        return int(frames[0]) if len(frames) else None

    @cached_property
    def capture_scalars(self) -> dict[str, np.ndarray]:
        """Per-vertex quantities (T, V) of the capture mesh that the run has (computed once)."""
        if self.capture is None:
            return {}
        out = {}
        if K.VERTEX_ERROR in self.capture:
            out["error"] = self.capture[K.VERTEX_ERROR]
        if K.REPROJECTION_ERROR in self.capture:
            out["reprojection"] = self.capture[K.REPROJECTION_ERROR]
        vertices = self.capture.get(K.VERTICES3D, self.capture[K.VERTICES])
        if self.first_valid is not None:
            out["displacement"] = np.linalg.norm(vertices - vertices[self.first_valid][None], axis=2)
        if K.VISIBILITY in self.capture:
            out["visibility"] = self.capture[K.VISIBILITY]
        if K.FEATURE_CONFIDENCE in self.capture:
            confidence = np.full(self.capture[K.VERTICES].shape[:2], np.nan, np.float32)
            confidence[:, self.capture[K.FEATURE_INDEX]] = self.capture[K.FEATURE_CONFIDENCE]
            out["confidence"] = confidence
        return out

    def close(self) -> None:
        for video in (self.source, self.cartoon):
            if video is not None:
                video.close()


def _load_npz(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except Exception as exc:
        raise InputError(f"{path}: cannot read it ({exc}); the run may not have finished") from exc


def _manifest(folder: Path) -> dict:
    path = folder / MANIFEST_JSON
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return {}


def _source_video(folder: Path, manifest: dict) -> tuple[Path | None, str]:
    if (folder / SOURCE_MP4).is_file():
        return folder / SOURCE_MP4, SOURCE_MP4
    for params in (manifest.get("params") or {}).values():
        video = params.get("path") if isinstance(params, dict) else None
        if isinstance(video, str) and Path(video).is_file():
            return Path(video), f"the input video {video}"
    if (folder / OVERLAY_MP4).is_file():
        return folder / OVERLAY_MP4, "overlay.mp4 (the mesh is drawn into it; no source.mp4)"
    return None, "no video of the source frames in the run"


def load_run(folder: str | Path) -> RunData:
    """Find and load what ``folder`` holds.

    Raises
    ------
    nodeflow_capture.errors.InputError
        When the folder does not exist, holds none of the run files, or its
        files disagree on the number of frames.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such run folder")
    arrays = {name: _load_npz(folder / name) for name in KNOWN}
    if all(a is None for a in arrays.values()):
        finished = (
            ""
            if (folder / MANIFEST_JSON).is_file()
            else "; there is no manifest.json either, so the run did not finish"
        )
        raise InputError(f"{folder}: none of {', '.join(KNOWN)} is there — nothing to show{finished}")
    counts = {name: len(a[K.VALID]) for name, a in arrays.items() if a is not None and K.VALID in a}
    if len(set(counts.values())) > 1:
        raise InputError(
            f"{folder}: the files disagree on the number of frames "
            f"({', '.join(f'{k}: {v}' for k, v in counts.items())})"
        )
    if not counts:
        raise InputError(
            f"{folder}: {', '.join(n for n, a in arrays.items() if a is not None)} "
            "has no 'valid' array; is it a nodeflow run?"
        )
    frames = next(iter(counts.values()))
    capture = arrays[CAPTURE_NPZ]
    if capture is not None and "vertices" not in capture:
        raise InputError(f"{folder / 'capture.npz'}: no vertices in it (no face was ever captured)")
    time_s = next(a[K.TIME_S] for a in arrays.values() if a is not None and K.TIME_S in a)
    fps = float(1.0 / np.median(np.diff(time_s))) if len(time_s) > 1 and np.all(np.diff(time_s) > 0) else 30.0
    run = RunData(folder, frames, fps, capture, arrays[RETARGET_NPZ], arrays[TARGET3D_NPZ])
    manifest = _manifest(folder)
    if capture is not None:
        path, run.source_note = _source_video(folder, manifest)
        run.source = VideoFrames(path) if path is not None else None
        run.source_is_input = run.source_note.startswith("the input video")
        if path is None:
            run.notes.append(run.source_note)
    if (folder / CARTOON_MP4).is_file():
        run.cartoon = VideoFrames(folder / CARTOON_MP4)
    return run
