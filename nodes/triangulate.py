"""Triangulate: every vertex every frame in 3D from both views and the calibration (SPEC §3).

See :func:`nodes.stereo.triangulate.triangulate`: linear triangulation, then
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
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.ports import Input, Output
from nodes.calibrated import Calibrated
from nodes.stereo.calibration import StereoCalibration
from nodes.stereo.triangulate import triangulate
from nodes.types import CONFIDENCE, VERTICES, VERTICES3D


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
