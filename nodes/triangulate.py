"""Triangulate: every vertex every frame in 3D from both views and the calibration (SPEC §3).

See :func:`nodeflow_capture.stereo.triangulate.triangulate`: linear triangulation, then
Gauss–Newton on the reprojection error; the per-vertex reprojection error is
the confidence; points in the left camera frame, mm.

YAML::

    tri:
      type: Triangulate
      inputs: {left: left.vertices, right: right.vertices, camera: src.calibration@latest}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.calibrated import Calibrated
from nodeflow_capture.stereo.calibration import StereoCalibration
from nodeflow_capture.stereo.triangulate import triangulate
from nodeflow_capture.types import CONFIDENCE, VERTICES, VERTICES3D
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.ports import Input, Output


class Triangulate(Calibrated):
    """Every vertex in 3D (left camera frame, mm) from both views' positions, with its reprojection error."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        refine: int = Field(3, ge=0, le=20, description="Gauss-Newton steps on reprojection error (0: DLT)")

    left = Input(VERTICES, description="left-view vertices, px")
    right = Input(VERTICES, description="right-view vertices, px")
    vertices3d = Output(VERTICES3D, description="vertices (V,3), mm, left camera frame")
    reprojection_error = Output(CONFIDENCE, description="per-vertex mean reprojection error, px")

    def process(self, timestamp: int, left: np.ndarray, right: np.ndarray,
                camera: StereoCalibration | None = None) -> dict[str, Any]:
        if left.shape != right.shape:
            raise UserError(f"{self.id}: {left.shape} left vertices but {right.shape} right vertices")
        points, error = triangulate(self.rig(camera), left, right, self.params.refine)
        return {"vertices3d": points.astype(np.float32), "reprojection_error": error.astype(np.float32)}
