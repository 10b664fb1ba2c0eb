"""StereoMatch: the left view's mesh found in the right view, along the epipolar lines (SPEC §3).

See :func:`nodeflow_capture.stereo.match.match_points`. Runs on the first frame and
whenever a new left mesh arrives (the left view re-detected the face and
re-posed its mesh), so the right view's tracker restarts from the new match;
frames of another size than the calibration's are an error.

YAML::

    match:
      type: StereoMatch
      inputs: {frame: src.frame, right: src.right, mesh: left.mesh@latest, camera: src.calibration@latest}
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from nodeflow_capture.calibrated import Calibrated
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.stereo.match import match_points
from nodeflow_capture.types import CONFIDENCE, FRAME, MESH, POINTS, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.ports import Input, Output


class StereoMatch(Calibrated):
    """The left mesh found in the right view: epipolar ZNCC search, sub-pixel."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        window: int = Field(6, ge=2, le=15, description="half size of the matching window, px")
        min_depth: float = Field(300.0, gt=0, description="nearest depth searched, mm")
        max_depth: float = Field(2000.0, gt=0, description="farthest depth searched, mm")
        max_jump: float = Field(2.0, gt=0, description="disparity step to mesh neighbours that marks an "
                                                        "outlier, px")

    frame = Input(FRAME, description="left frames")
    right = Input(FRAME, description="right frames")
    mesh = Input(MESH, description="the left view's mesh (hold it with @latest)")
    right_mesh = Output(MESH, description="the same mesh in the right view, on each new left mesh")
    points = Output(POINTS, description="the right view's feature points, on each new left mesh")
    score = Output(CONFIDENCE, description="ZNCC of each vertex's match, on each new left mesh")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._matched: Mesh | None = None

    def process(self, timestamp: int, frame: Frame, right: Frame, mesh: Mesh,
                camera: StereoCalibration | None = None) -> dict[str, Any] | None:
        if mesh is self._matched:
            return None
        p = self.params
        calibration = self.rig(camera).sized(frame.shape[::-1], f"{self.id} (left view)")
        calibration.check_size(right.shape[::-1], f"{self.id} (right view)")
        result = match_points(frame.gray, right.gray, mesh.vertices, mesh.triangles, calibration,
                              (p.min_depth, p.max_depth), p.window, p.max_jump)
        self._matched = mesh
        vertices = result.points.astype(np.float32)
        low = int(np.sum(result.score < 0.6))
        if low:
            self.run.report.append(f"{self.id}: {low} of {len(vertices)} vertices matched with ZNCC < 0.6")
        return {"right_mesh": replace(mesh, vertices=vertices),
                "points": np.ascontiguousarray(vertices[mesh.feature_index]),
                "score": result.score.astype(np.float32)}
