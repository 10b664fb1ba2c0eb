"""DetectorInit: feature points from a face detection — the first frame and every re-detection.

OpenCV's Haar cascade (shipped in ``cv2.data``) finds the largest face; the
median iBUG-68 shape relative to that detector's box
(``nodes/data/mean_shape_haar.json``, made by ``scripts/make_mean_shape.py``
from the training faces) is placed in it and reduced to the markup. It is the
stand-in for the Active Shape Model (a type swap away once that lands): its
points are good to about 5 % of the face width, enough to start the mesh
tracker, not a landmark fit. ``points`` (a .pts / .json / .csv file) replaces
the detection on the first frame, for manual correction.

It runs on the first frame and whenever ``redetect`` is true (the tracking
monitor's ``lost``, through a back edge) until a face is found. "No face" is
a normal result (``found`` is false); a run in which no face was ever found
ends with :class:`NoFaceError` (exit code 4).

YAML::

    init:
      type: DetectorInit
      inputs: {frame: src.frame, redetect: monitor.lost@prev}
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.markup import load_markup
from nodes.types import FRAME, POINTS, Frame

MEAN_SHAPE = Path(__file__).parent / "data" / "mean_shape_haar.json"


class NoFaceError(UserError):
    """No face in the whole clip."""

    exit_code = 4


class HaarFaceDetector:
    """The largest frontal face in a gray image, as (x, y, w, h) px or None."""

    def __init__(self, scale_factor: float = 1.1, min_neighbors: int = 5, min_face: float = 0.12,
                 work_width: int = 480):
        self.cascade = cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")
        if self.cascade.empty():
            raise UserError("OpenCV's Haar face cascade could not be loaded from cv2.data")
        self.scale_factor, self.min_neighbors = scale_factor, min_neighbors
        self.min_face, self.work_width = min_face, work_width

    def detect(self, gray: np.ndarray) -> tuple[float, float, float, float] | None:
        h, w = gray.shape
        s = min(1.0, self.work_width / w)
        small = gray
        if s < 1:
            small = cv2.resize(gray, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
        side = int(self.min_face * min(small.shape))
        boxes = self.cascade.detectMultiScale(small, self.scale_factor, self.min_neighbors,
                                              minSize=(side, side))
        if len(boxes) == 0:
            return None
        x, y, bw, bh = max(boxes, key=lambda b: b[2] * b[3])
        return x / s, y / s, bw / s, bh / s


def mean_shape() -> np.ndarray:
    """(68, 2) iBUG shape in units of the Haar box (origin at its top-left corner)."""
    return np.asarray(json.loads(MEAN_SHAPE.read_text())["shape"], np.float64)


class DetectorInit(Node):
    """Feature points from a Haar face detection and the mean shape (first frame, re-detection)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        markup: str = Field("capture44", description="markup of the capture")
        points: str | None = Field(None, description="first-frame points file (replaces the detection)")
        scale_factor: float = Field(1.1, gt=1, description="Haar pyramid scale step")
        min_neighbors: int = Field(5, ge=1, description="Haar detections needed to accept a face")
        min_face: float = Field(0.12, gt=0, le=1, description="smallest face, share of the frame side")

    frame = Input(FRAME, description="frames")
    redetect = Input(Value(bool), optional=True, description="look for the face again (back edge)")
    points = Output(POINTS, description="feature points in markup order, px")
    found = Output(Value(bool), description="whether a face was found (emitted when it looked)")

    def open(self) -> None:
        p = self.params
        self.markup = load_markup(p.markup)
        self.detector = HaarFaceDetector(p.scale_factor, p.min_neighbors, p.min_face)
        self.shape = mean_shape()
        self._file_points = None if p.points is None else self.markup.read_points(p.points)
        self.reset()
        self.frames = 0
        self.faces = 0

    def reset(self) -> None:
        self._looking = True

    def process(self, timestamp: int, frame: Frame, redetect: bool | None = None) -> dict[str, Any] | None:
        self.frames += 1
        if redetect:
            self._looking = True
        if not self._looking:
            return None
        if self._file_points is not None and self.frames == 1:
            points = self._file_points.copy()
        else:
            box = self.detector.detect(frame.gray_u8)
            if box is None:
                return {"found": False}
            x, y, w, _ = box
            points = self.markup.select(self.shape * w + [x, y])
        self._looking = False
        self.faces += 1
        return {"points": points, "found": True}

    def close(self) -> None:
        if getattr(self, "frames", 0) and not self.faces:
            raise NoFaceError(f"no face was found in any of the {self.frames} frames")
