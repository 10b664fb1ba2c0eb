"""LandmarksFile: first-frame feature points read from a file (ASMInit's ``file`` variant).

Reads iBUG ``.pts``, JSON or CSV (68 landmarks, reduced to the markup, or
the markup's points directly) and emits them with the first frame — which is
also how a user corrects the first frame by hand. A file cannot re-detect a
lost face, so later frames get nothing.

YAML::

    init:
      type: LandmarksFile
      params: {path: "${points}"}
      inputs: {frame: src.frame}
"""

from __future__ import annotations

from typing import Any

from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import FRAME, POINTS, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Output


class LandmarksFile(Node):
    """Feature points from a .pts / .json / .csv file, emitted on the first frame."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        path: str = Field(description="landmarks file: 68 iBUG points or the markup's points, px")
        markup: str = Field("capture44", description="markup of the capture")

    frame = Input(FRAME, description="frames (the first one gets the points)")
    points = Output(POINTS, description="feature points in markup order, px")

    def open(self) -> None:
        self._points = load_markup(self.params.markup).read_points(self.params.path)
        self._sent = False

    def reset(self) -> None:
        self._sent = False

    def process(self, timestamp: int, frame: Frame) -> dict[str, Any] | None:
        if self._sent:
            return None
        h, w = frame.shape
        p = self._points
        if (p[:, 0] < 0).any() or (p[:, 1] < 0).any() or (p[:, 0] > w - 1).any() or (p[:, 1] > h - 1).any():
            raise UserError(f"{self.params.path}: points fall outside the {w}x{h} frame")
        self._sent = True
        return {"points": p.copy()}
