"""Metrics3D: the 3D capture against ground truth — vertex error in mm, reprojection error in px.

Per frame: the distance of every triangulated vertex from the true 3D
position of the surface point the left view's mesh vertex was on at frame 0
(``truth.map3d``, SyntheticStereo). At the end: median and 95th percentile
over all frames (streaming histograms, 0.001 mm bins), the mean and median
reprojection error, written to ``metrics3d.json`` and reported. Without
ground truth only the reprojection error is summarised.

YAML::

    metrics3d:
      type: Metrics3D
      inputs: {mesh: left.mesh@latest, vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error,
               truth: src.truth}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.evaluation.histogram import ErrorHistogram
from nodeflow_capture.types import CONFIDENCE, MESH, VERTICES3D, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow import jsonfile
from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value


class Metrics3D(Node):
    """3D vertex error against ground truth (mm) and reprojection error (px) of a stereo capture."""

    cacheable = False  # it writes its file on close: taken from the batch cache it would write none

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        path: str = Field("metrics3d.json", description="summary file in the run folder")

    mesh = Input(MESH, description="the left view's mesh (hold it with @latest)")
    vertices3d = Input(VERTICES3D, description="triangulated vertices, mm")
    reprojection_error = Input(CONFIDENCE, optional=True, description="per-vertex reprojection error, px")
    truth = Input(Value(object), optional=True, description="ground truth: .map3d(points0)")
    error3d = Output(CONFIDENCE, description="per-vertex 3D error this frame, mm")

    def open(self) -> None:
        self._errors = ErrorHistogram(0.001, 200.0)
        self._reprojection = ErrorHistogram(0.0005, 50.0)
        self._reprojection_sum, self._reprojection_n, self._frames = 0.0, 0, 0

    def process(
        self,
        timestamp: int,
        mesh: Mesh,
        vertices3d: np.ndarray,
        reprojection_error: Any = None,
        truth: Any = None,
    ) -> dict[str, Any] | None:
        self._frames += 1
        if reprojection_error is not None:
            finite = reprojection_error[np.isfinite(reprojection_error)]
            self._reprojection.add(finite)
            self._reprojection_sum += float(finite.sum())
            self._reprojection_n += finite.size
        if truth is None:
            return None
        error = np.linalg.norm(vertices3d - truth.map3d(mesh.vertices), axis=1).astype(np.float32)
        self._errors.add(error)
        return {"error3d": error}

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"frames": self._frames}
        if self._errors.n:
            out["vertex_error_mm"] = self._errors.summary()
        if self._reprojection_n:
            out["reprojection_error_px"] = {
                "mean": self._reprojection_sum / self._reprojection_n,
                **self._reprojection.summary(),
            }
        return out

    def close(self) -> None:
        s = self.summary()
        if self.run.out_dir is not None:
            self.run.output_path(self.params.path).write_text(jsonfile.dumps(s))
        parts = []
        if "vertex_error_mm" in s:
            e = s["vertex_error_mm"]
            parts.append(f"3D vertex error median {e['median']:.3f} mm, p95 {e['p95']:.3f} mm")
        if "reprojection_error_px" in s:
            parts.append(f"reprojection error mean {s['reprojection_error_px']['mean']:.3f} px")
        if parts:
            self.run.report.append("stereo: " + "; ".join(parts) + f" over {s['frames']} frames")
