"""LKTracker: pyramidal Lucas–Kanade per feature point (SPEC §2.1; Baker & Matthews 2004).

Each point is tracked independently from the previous frame with a search
window chosen by its group (the paper: eyes 5x15, since eye points move
mostly vertically; mouth 15x15). The forward–backward error (track forward,
then back, and compare with the start) becomes a confidence in [0, 1].

First frame / re-detection: when ``init`` points arrive they are emitted as
they are (confidence 1). Without a previous frame or previous points there
is nothing to track and nothing is emitted. Stateless: the previous frame
and points come in through back edges.

YAML::

    lk:
      type: LKTracker
      params: {windows: {eyes: [5, 15], mouth: [15, 15]}}
      inputs: {frame: src.frame, prev_frame: src.frame@prev, prev_points: pf.points@prev,
               init: init.points}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.lk import LKParams, track_points
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import CONFIDENCE, FRAME, POINTS, Frame

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class LKTracker(Node):
    """Pyramidal Lucas–Kanade per feature point, windows per point group, forward–backward confidence."""

    Params = LKParams

    frame = Input(FRAME, description="this frame")
    prev_frame = Input(FRAME, optional=True, description="previous frame (back edge)")
    prev_points = Input(POINTS, optional=True, description="previous points (back edge)")
    init = Input(POINTS, optional=True, description="points from a detector: restart here")
    points = Output(POINTS, description="tracked points, px")
    confidence = Output(CONFIDENCE, description="per point, 0..1")
    fb_error = Output(CONFIDENCE, description="forward–backward error per point, px")

    def open(self) -> None:
        self.groups = load_markup(self.params.markup).group_of_points()

    def process(self, timestamp: int, frame: Frame, prev_frame: Frame | None = None,
                prev_points: np.ndarray | None = None,
                init: np.ndarray | None = None) -> dict[str, Any] | None:
        if init is not None:
            n = len(init)
            return {"points": np.asarray(init, np.float32), "confidence": np.ones(n, np.float32),
                    "fb_error": np.zeros(n, np.float32)}
        if prev_frame is None or prev_points is None:
            return None
        groups = self.groups if len(self.groups) == len(prev_points) else ["all"] * len(prev_points)
        pts, conf, fb = track_points(prev_frame, frame, prev_points, groups, self.params)
        return {"points": pts, "confidence": conf, "fb_error": fb}
