"""LKVertexTracker: the baseline — plain pyramidal LK on every mesh vertex, chained frame to frame.

What a user writes in ten lines of OpenCV: ``cv2.calcOpticalFlowPyrLK`` from
the previous frame's positions of all vertices, one window for all, no
mesh, no filter. The ablations compare the method against it.

YAML::

    lkv:
      type: LKVertexTracker
      inputs: {frame: src.frame, prev_frame: src.frame@prev, mesh: mesh.mesh@latest,
               prev_vertices: lkv.vertices@prev}
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from nodeflow_capture.types import FRAME, MESH, VERTICES, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class LKVertexTracker(Node):
    """Baseline: pyramidal LK on every vertex from the previous frame (no mesh, no filter)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        window: int = Field(21, ge=3, description="LK window side, px")
        levels: int = Field(3, ge=0, le=6, description="pyramid levels")

    frame = Input(FRAME, description="this frame")
    mesh = Input(MESH, description="the mesh (its vertices start the tracks)")
    prev_frame = Input(FRAME, optional=True, description="previous frame (back edge)")
    prev_vertices = Input(VERTICES, optional=True, description="previous positions (back edge)")
    vertices = Output(VERTICES, description="tracked vertices, px")

    def process(self, timestamp: int, frame: Frame, mesh: Mesh, prev_frame: Frame | None = None,
                prev_vertices: np.ndarray | None = None) -> dict[str, Any]:
        if prev_frame is None or prev_vertices is None or len(prev_vertices) != mesh.n_vertices:
            return {"vertices": mesh.vertices.copy()}
        p = self.params
        pts = np.ascontiguousarray(prev_vertices, np.float32).reshape(-1, 1, 2)
        new, status, _ = cv2.calcOpticalFlowPyrLK(prev_frame.gray_u8, frame.gray_u8, pts, None,
                                                  winSize=(p.window, p.window), maxLevel=p.levels)
        ok = status.ravel() == 1
        out = pts.copy()
        out[ok] = new[ok]
        return {"vertices": out.reshape(-1, 2)}
