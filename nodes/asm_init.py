"""ASMInit: the face's landmarks on the first frame and on every re-detection.

Variants (``variant``):

* ``asm`` (default) — OpenCV cascade detection, then the multi-resolution
  Active Shape Model search (:mod:`nodeflow_capture.asm`) from the detector kind's mean
  shape; on a re-detection the search starts from the last good shape's
  parameters posed in the new box.
* ``box`` — the detector kind's mean shape in the box, no search (ablation).
* ``file`` — the first frame's points from ``points`` (iBUG ``.pts``, JSON or
  CSV; 68 landmarks or the markup's points), for manual correction;
  re-detections use the ASM.

With ``points`` set, any variant takes the first frame from that file.
It runs on the first frame and whenever ``redetect`` is true (the tracking
monitor's ``lost``, through a back edge) until a face is found. With
``face`` (the capture's valid vertices of the previous frame, a back edge)
a re-detection within ``part_frames`` of the face's last valid frame refuses
a box smaller than ``part_share`` of that face with its centre inside it:
a part of the face just lost, not a face (an object over the mouth takes
the face away, and the cascade finds one on an eye, whose fit scores like a
face — single_face with a dark object across the mouth: valid frames at
71 % NME), and a face whose fit finds more than ``max_covered`` of its
landmarks covered: the new mesh's photometric reference would hold the
cover, and its fit has the mouth on it (10–16 % NME while the object was
there, 6.5 % after it left against the clean clip's 3.3 %). Those frames
stay without a face until it is clear again. "No face" is
a normal result (``found`` is false); a run in which no face was ever found
ends with :class:`NoFaceError` (exit code 4).

YAML::

    init:
      type: ASMInit
      params: {variant: asm}
      inputs: {frame: src.frame, redetect: capture.lost@prev}
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from nodeflow_capture.asm.detect import FaceDetector
from nodeflow_capture.asm.fit import best_fit, start_shape
from nodeflow_capture.asm.model_file import DEFAULT_MODEL, ASMModel
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import FRAME, POINTS, VERTICES, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.cache import file_token
from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output, Value

LANDMARKS = Array((68, 2), "float32")


class NoFaceError(UserError):
    """No face in the whole clip."""

    exit_code = 4


class ASMInit(Node):
    """Face landmarks by detection and Active Shape Model search (first frame, re-detection)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        variant: Literal["asm", "box", "file"] = Field("asm", description="asm search, detector box, or file")
        model: str | None = Field(None, description="ASM model file (.npz; default: the shipped model)")
        search: Literal["regression", "profiles", "regression+profiles"] | None = Field(
            None, description="landmark search (default: the model's, regression)")
        profile: Literal["2d", "1d"] | None = Field(None, description="profiles (default: the model's)")
        markup: str = Field("capture44", description="markup of the capture")
        points: str | None = Field(None, description="first-frame landmarks file (.pts / .json / .csv)")
        seed_from_last: bool = Field(True, description="re-detections start from the last good shape")
        min_neighbors: int = Field(3, ge=1, description="cascade detections needed to accept a face")
        confirm_fallbacks: bool = Field(True, description="a second cascade must confirm rotated / profile "
                                        "detections (fewer false faces in video)")
        min_face: float = Field(0.15, gt=0, le=1, description="smallest face, share of the frame side")
        part_share: float = Field(0.7, ge=0, le=1, description="a re-detection narrower than this share "
                                  "of the face last seen (its vertices' width; a cascade's box of a "
                                  "face is about 1.4 times it), its centre inside it, is a part of that "
                                  "face and refused (0: none is)")
        max_covered: float = Field(0.2, ge=0, le=1, description="a re-detection whose fit finds more than "
                                   "this share of the landmarks covered (an object over the mouth) is "
                                   "refused: a mesh made then would take the cover for the face (1: none is)")
        part_frames: int = Field(90, ge=0, description="frames after the face's last valid frame during "
                                 "which part_share and max_covered apply")

    frame = Input(FRAME, description="frames")
    redetect = Input(Value(bool), optional=True, description="look for the face again (back edge)")
    face = Input(VERTICES, optional=True, description="the capture's valid vertices on the previous frame, "
                 "px (back edge): the face a re-detection must not be a part of")
    points = Output(POINTS, description="feature points in markup order, px")
    landmarks = Output(LANDMARKS, description="the 68 iBUG landmarks, px (NaN when read from a markup file)")
    found = Output(Value(bool), description="whether a face was found (emitted when it looked)")
    score = Output(Value(float), description="fit score: mean Mahalanobis distance per profile value")
    ms = Output(Value(float), description="time taken by detection and search, ms")

    def open(self) -> None:
        p = self.params
        if p.variant == "file" and p.points is None:
            raise UserError("ASMInit variant 'file' needs params.points (a .pts, .json or .csv file)")
        self.markup = load_markup(p.markup)
        self.model = ASMModel.load(p.model)
        changes = {k: v for k, v in (("search", p.search), ("profile", p.profile)) if v is not None}
        if changes:
            self.model = dataclasses.replace(
                self.model, settings=dataclasses.replace(self.model.settings, **changes))
        self.detector = FaceDetector(min_neighbors=p.min_neighbors, min_face=p.min_face,
                                     confirm_fallbacks=p.confirm_fallbacks)
        self._file = None if p.points is None else read_landmarks(p.points)
        if self._file is not None and len(self._file) not in (68, self.markup.size):
            raise UserError(f"{p.points}: {len(self._file)} points; expected 68 iBUG landmarks or the "
                            f"{self.markup.size} points of markup '{self.markup.name}'")
        self.frames = self.faces = 0
        self.reset()

    def cache_token(self) -> str:
        """The model file and the first-frame points file (the code is in the cache key already)."""
        model = Path(self.params.model) if self.params.model else DEFAULT_MODEL
        return json.dumps([file_token(p) for p in (model, self.params.points) if p])

    def reset(self) -> None:
        self._looking = True
        self._last_params: np.ndarray | None = None
        self._face_box: np.ndarray | None = None
        self._face_age = 0

    def process(self, timestamp: int, frame: Frame, redetect: bool | None = None,
                face: np.ndarray | None = None) -> dict[str, Any] | None:
        self.frames += 1
        self._face_age += 1
        if face is not None and np.isfinite(face).all() and len(face):
            self._face_box = np.r_[np.min(face, axis=0), np.max(face, axis=0)]
            self._face_age = 0
        if redetect:
            self._looking = True
        if not self._looking:
            return None
        t0 = time.perf_counter()
        if self._file is not None and self.frames == 1:
            landmarks, score = self._file, float("nan")
        else:
            found = self._detect_and_fit(frame)
            if found is None:
                return {"found": False, "ms": 1000 * (time.perf_counter() - t0)}
            landmarks, score = found
        self._looking = False
        self.faces += 1
        points = (self.markup.select(landmarks) if len(landmarks) == 68 else landmarks).astype(np.float32)
        full = landmarks if len(landmarks) == 68 else np.full((68, 2), np.nan)
        return {"points": points, "landmarks": full.astype(np.float32), "found": True, "score": score,
                "ms": 1000 * (time.perf_counter() - t0)}

    def _face_seen_recently(self) -> bool:
        """Whether a face was seen valid within the last ``part_frames`` frames."""
        return self._face_box is not None and self._face_age <= self.params.part_frames

    def _part_of_face(self, detection) -> bool:
        """Whether a detection is narrower than ``part_share`` of the face last seen (within
        ``part_frames`` of it) and centred inside it."""
        if not self._face_seen_recently():
            return False
        x0, y0, x1, y1 = self._face_box
        cx, cy = detection.centre
        inside = x0 <= cx <= x1 and y0 <= cy <= y1
        return bool(inside and detection.width < self.params.part_share * (x1 - x0))

    def _detect_and_fit(self, frame: Frame) -> tuple[np.ndarray, float] | None:
        candidates = [d for d in self.detector.candidates(frame.gray_u8) if not self._part_of_face(d)]
        if not candidates:
            return None
        seed = self._last_params if self.params.seed_from_last else None
        if self.params.variant == "box":
            return start_shape(self.model, candidates[0], seed), float("nan")
        _, fit, _ = best_fit(self.model, frame.gray_u8, candidates, seed)
        if self._face_seen_recently() and fit.covered is not None \
                and float(np.mean(fit.covered > 0.5)) > self.params.max_covered:
            return None
        self._last_params = fit.params
        return fit.points, fit.score

    def close(self) -> None:
        if self.frames and not self.faces:
            raise NoFaceError(f"no face was found in any of the {self.frames} frames")
