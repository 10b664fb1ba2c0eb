"""MarkupSelect: the capture's feature points from a full landmark set (iBUG 68 → 44)."""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import POINTS
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output


class MarkupSelect(Node):
    """Select (and average, where the markup says so) the markup's points from 68 landmarks.

    YAML::

        init: {type: MarkupSelect, inputs: {landmarks: src.first_landmarks}}
    """

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        markup: str = Field("capture44", description="markup to select")

    landmarks = Input(Array((68, 2), "float32"), description="iBUG-68 landmarks, px")
    points = Output(POINTS, description="markup points, px")

    def open(self) -> None:
        self.markup = load_markup(self.params.markup)

    def process(self, timestamp: int, landmarks: np.ndarray) -> dict[str, Any]:
        return {"points": self.markup.select(landmarks)}
