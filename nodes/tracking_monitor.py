"""TrackingMonitor: per-frame validity, loss declaration, and the re-detection request.

Two signals declare the face lost: the median forward–backward confidence
of the LK feature points falls below ``min_confidence`` (after a cut or an
occlusion LK cannot track back to where it started), or the mesh tracker's
photometric residual (per reference pixel, after the gain/bias fit) jumps
above ``ratio`` times its median over the last ``window`` valid frames (and
the absolute ``floor``). Expressions raise the residual gradually (teeth,
wrinkles); a cut or an occluder raises it at once. A lost face stays lost until a
new mesh arrives (a re-detection): frames in between are invalid and their
vertices are withheld, never invented. ``lost`` feeds the detector's
``redetect`` through a back edge.

YAML::

    monitor:
      type: TrackingMonitor
      inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, residual: lm.residual,
               confidence: lk.confidence}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.types import CONFIDENCE, MESH, VERTICES, Mesh


class TrackingMonitor(Node):
    """Declares frames valid or the face lost from the tracker's residual and LK confidence."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        ratio: float = Field(8.0, gt=1, description="lost when residual > ratio x recent median")
        floor: float = Field(100.0, ge=0, description="residuals below this never mean lost, gray²")
        min_confidence: float = Field(0.3, ge=0, le=1, description="lost when median LK confidence is lower")
        window: int = Field(5, ge=1, description="recent valid frames whose residual median is the baseline")

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices, px")
    residual = Input(Value(float), description="tracker residual, gray levels²")
    confidence = Input(CONFIDENCE, optional=True, description="LK confidence per feature point")
    valid_vertices = Output(VERTICES, description="the vertices, on valid frames only")
    valid = Output(Value(bool), description="whether this frame's mesh is trusted")
    lost = Output(Value(bool), description="true from the frame the face is lost until a new mesh")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._mesh: Mesh | None = None
        self._history: list[float] = []
        self._lost = False

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray, residual: float,
                confidence: np.ndarray | None = None) -> dict[str, Any]:
        p = self.params
        if mesh is not self._mesh:
            self._mesh, self._history, self._lost = mesh, [], False
        if not self._lost:
            baseline = float(np.median(self._history)) if self._history else None
            too_high = baseline is not None and residual > max(p.ratio * baseline, p.floor)
            unsure = confidence is not None and float(np.median(confidence)) < p.min_confidence
            broken = not np.isfinite(vertices).all()
            if too_high or unsure or broken:
                self._lost = True
            elif residual > 0:
                self._history = [*self._history[-(p.window - 1):], residual]
        out: dict[str, Any] = {"valid": not self._lost, "lost": self._lost}
        if not self._lost:
            out["valid_vertices"] = vertices
        return out
