"""LandmarkAnchor: an independent landmark estimate on every frame, to bound the tracker's drift.

Tracking alone (LK + particle filter + LM) accumulates its errors over a clip;
on real video it leaves the face. This node fits the Active Shape Model on
every ``every``-th frame, started from the frontal mean shape posed by the
similarity onto the tracked points (:func:`nodes.asm.track.fit_tracked`): an
estimate that does not drift, since each frame's search starts afresh and
only the pose is carried over. The particle filter takes it as a second
observation and the mesh tracker as a soft constraint on the feature
vertices; the tracking monitor compares it with the tracked mesh.

``variant: none`` emits nothing: the paper's pure tracking (for ablations).
On a frame with ``init`` points (a detection, or a file's points) the anchor
is those points. With ``debias`` the fit is made there too and its offset
from the points kept: later anchors are the fit plus that offset, so where
the init points define the convention (exact ground truth of a synthetic
clip, a user's corrected points) a fit that places this face's landmarks
differently does not pull the tracker away from them. Without it (the
default, as with ASM detections) the fit also corrects a start that is off.

YAML::

    anchor:
      type: LandmarkAnchor
      inputs: {frame: inputs.frame, points: lk.points, init: inputs.init}
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.cache import file_token
from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.asm.model_file import DEFAULT_MODEL, ASMModel
from nodes.asm.track import fit_tracked
from nodes.markup import load_markup
from nodes.types import FRAME, POINTS, Frame


class LandmarkAnchor(Node):
    """Per-frame ASM landmarks started from the tracked pose: the anchor that bounds drift."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        variant: Literal["asm", "none"] = Field("asm", description="ASM fit from the tracked pose, or none "
                                                "(the paper's pure tracking)")
        model: str | None = Field(None, description="ASM model file (.npz; default: the shipped model)")
        markup: str = Field("capture44", description="markup of the tracked points")
        every: int = Field(1, ge=1, description="fit on every n-th frame")
        debias: bool = Field(False, description="keep the offset between the init points and the fit on "
                             "their frame (when the init points are the convention: ground truth, a "
                             "user's corrected points); off, the fit corrects a wrong start")

    frame = Input(FRAME, description="this frame")
    points = Input(POINTS, optional=True, description="tracked feature points this frame (LK), px")
    init = Input(POINTS, optional=True, description="points of a detection (first frame, re-detection)")
    anchor = Output(POINTS, description="the landmark estimate, feature points in markup order, px")
    score = Output(Value(float), description="fit score: patch Mahalanobis distance per value (~1 on a "
                   "face; large off one); 0 for init points")
    ms = Output(Value(float), description="time taken by the fit, ms")

    def open(self) -> None:
        markup = load_markup(self.params.markup)
        self._selection = markup.select(np.eye(68), np.float64)
        self._model = ASMModel.load(self.params.model) if self.params.variant == "asm" else None
        self._count = 0
        self._offset: np.ndarray | float = 0.0

    def cache_token(self) -> str:
        """The model file (the code is in the cache key already)."""
        return json.dumps(file_token(Path(self.params.model) if self.params.model else DEFAULT_MODEL))

    def reset(self) -> None:
        self._count = 0

    def process(self, timestamp: int, frame: Frame, points: np.ndarray | None = None,
                init: np.ndarray | None = None) -> dict[str, Any] | None:
        if self._model is None:
            return None
        t0 = time.perf_counter()
        if init is not None:
            self._count = 0
            self._offset = 0.0
            if self.params.debias:
                fit = fit_tracked(self._model, frame.gray_u8, init, self._selection)
                self._offset = np.asarray(init, np.float64) - self._selection @ fit.points
            return {"anchor": np.asarray(init, np.float32), "score": 0.0,
                    "ms": 1000 * (time.perf_counter() - t0)}
        self._count += 1
        if points is None or self._count % self.params.every:
            return None
        fit = fit_tracked(self._model, frame.gray_u8, points, self._selection)
        anchor = self._selection @ fit.points
        return {"anchor": (anchor + self._offset).astype(np.float32), "score": float(fit.score),
                "ms": 1000 * (time.perf_counter() - t0)}
