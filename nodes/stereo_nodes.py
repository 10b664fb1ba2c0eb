"""StereoMatch and Triangulate: the right view's mesh on the first frame, and every vertex in 3D every frame.

The rig's calibration comes either as a static file (``static: {calibration:
calibration.yaml}``, OpenCV YAML as ``nodeflow calibrate`` writes it) or as
a packet (``inputs: {camera: src.calibration}``, e.g. from SyntheticStereo);
frames of another size than the calibration's are an error.

YAML::

    match:
      type: StereoMatch
      inputs: {frame: src.frame, right: src.right, mesh: left.mesh@latest, camera: src.calibration@latest}
    tri:
      type: Triangulate
      inputs: {left: left.vertices, right: right.vertices, camera: src.calibration@latest}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output, Static
from nodes.stereo.calibration import StereoCalibration
from nodes.stereo.match import match_points
from nodes.stereo.triangulate import triangulate
from nodes.synthetic_stereo import CALIBRATION
from nodes.types import CONFIDENCE, FRAME, MESH, POINTS, VERTICES, Frame, Mesh

VERTICES3D = Array(("V", 3), "float32")


def _calibration(node: Node, camera: StereoCalibration | None) -> StereoCalibration:
    calibration = node.static.get("calibration") or camera
    if calibration is None:
        raise UserError(
            f"{node.id}: no calibration — give static: {{calibration: FILE}} or connect inputs.camera"
        )
    return calibration


class StereoMatch(Node):
    """The left mesh found in the right view: epipolar ZNCC search, sub-pixel.

    Runs on the first frame and whenever a new left mesh arrives (the left view
    re-detected the face and re-posed its mesh), so the right view's tracker
    restarts from the new match.
    """

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        window: int = Field(6, ge=2, le=15, description="half size of the matching window, px")
        min_depth: float = Field(300.0, gt=0, description="nearest depth searched, mm")
        max_depth: float = Field(2000.0, gt=0, description="farthest depth searched, mm")
        max_jump: float = Field(
            2.0, gt=0, description="disparity step to mesh neighbours that marks an outlier, px"
        )

    calibration = Static(StereoCalibration.load, optional=True, description="stereo calibration YAML")
    frame = Input(FRAME, description="left frames")
    right = Input(FRAME, description="right frames")
    mesh = Input(MESH, description="the left view's mesh (hold it with @latest)")
    camera = Input(
        CALIBRATION, optional=True, description="the calibration as a packet (hold it with @latest)"
    )
    right_mesh = Output(MESH, description="the same mesh in the right view, on each new left mesh")
    points = Output(POINTS, description="the right view's feature points, on each new left mesh")
    score = Output(CONFIDENCE, description="ZNCC of each vertex's match, on each new left mesh")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._matched: Mesh | None = None

    def process(
        self, timestamp: int, frame: Frame, right: Frame, mesh: Mesh, camera: StereoCalibration | None = None
    ) -> dict[str, Any] | None:
        if mesh is self._matched:
            return None
        p = self.params
        calibration = _calibration(self, camera)
        h, w = frame.shape
        calibration.check_size((w, h), f"{self.id} (left view)")
        calibration.check_size(right.shape[::-1], f"{self.id} (right view)")
        result = match_points(
            frame.gray,
            right.gray,
            mesh.vertices,
            mesh.triangles,
            calibration,
            (p.min_depth, p.max_depth),
            p.window,
            p.max_jump,
        )
        self._matched = mesh
        vertices = result.points.astype(np.float32)
        right_mesh = Mesh(
            vertices, mesh.triangles, mesh.feature_index, mesh.seam_index, mesh.seam_ends, mesh.seam_t
        )
        low = int(np.sum(result.score < 0.6))
        if low:
            self.run.report.append(f"{self.id}: {low} of {len(vertices)} vertices matched with ZNCC < 0.6")
        return {
            "right_mesh": right_mesh,
            "points": np.ascontiguousarray(vertices[mesh.feature_index]),
            "score": result.score.astype(np.float32),
        }


class Triangulate(Node):
    """Every vertex in 3D (left camera frame, mm) from both views' positions, with its reprojection error."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        refine: int = Field(
            3, ge=0, le=20, description="Gauss-Newton steps on the reprojection error (0: DLT)"
        )

    calibration = Static(StereoCalibration.load, optional=True, description="stereo calibration YAML")
    left = Input(VERTICES, description="left-view vertices, px")
    right = Input(VERTICES, description="right-view vertices, px")
    camera = Input(
        CALIBRATION, optional=True, description="the calibration as a packet (hold it with @latest)"
    )
    vertices3d = Output(VERTICES3D, description="vertices (V,3), mm, left camera frame")
    reprojection_error = Output(CONFIDENCE, description="per-vertex mean reprojection error, px")

    def process(
        self, timestamp: int, left: np.ndarray, right: np.ndarray, camera: StereoCalibration | None = None
    ) -> dict[str, Any]:
        if left.shape != right.shape:
            raise UserError(f"{self.id}: {left.shape} left vertices but {right.shape} right vertices")
        points, error = triangulate(_calibration(self, camera), left, right, self.params.refine)
        return {"vertices3d": points.astype(np.float32), "reprojection_error": error.astype(np.float32)}
