"""Landmarks68Writer: the 68 iBUG landmarks per frame, in the CSV layout OpenFace writes.

The landmarks of each detection (the first frame, every re-detection) are
tied to the capture mesh built on that frame (:mod:`nodeflow_capture.capture.landmark_map`)
and carried by the tracked vertices on the frames after it, so scripts
written for OpenFace's output read a capture directly::

    frame, timestamp, confidence, success, x_0, ..., x_67, y_0, ..., y_67

``frame`` counts from 1 as OpenFace's does; ``timestamp`` is in seconds;
``confidence`` is the mean tracking confidence of the feature points (0..1);
``success`` is 1 on valid frames; coordinates are pixels, ``nan`` where the
frame is invalid or the mesh does not carry the landmark. With ``pts_dir``
each valid frame's landmarks are also written as an iBUG ``.pts`` file.

YAML::

    landmarks: {type: Landmarks68Writer, inputs: {frame: src.frame, mesh: capture.mesh@latest,
                vertices: capture.vertices, landmarks: init.landmarks@latest}}
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from nodeflow_capture.capture.landmark_map import LandmarkMap, carry, map_points
from nodeflow_capture.io.landmarks import write_pts
from nodeflow_capture.io.run_folder import LANDMARKS68_CSV
from nodeflow_capture.types import CONFIDENCE, FRAME, MESH, VERTICES, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Array, Input

OPENFACE_HEADER = ["frame", "timestamp", "confidence", "success",
                   *(f"x_{i}" for i in range(68)), *(f"y_{i}" for i in range(68))]


class Landmarks68Writer(Node):
    """Write the 68 landmarks of every frame as OpenFace's CSV (and optionally .pts files)."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        csv: str = Field(LANDMARKS68_CSV, description="CSV in OpenFace's layout, in the run folder")
        pts_dir: str | None = Field(None, description="folder of per-frame .pts files (null: none)")
        reach: float = Field(0.3, gt=0, description="landmarks farther from the mesh than this share of "
                                                     "its RMS radius are not carried (nan)")

    frame = Input(FRAME, description="every frame (frames without vertices are unsuccessful)")
    mesh = Input(MESH, optional=True, description="the capture mesh (hold it with @latest)")
    vertices = Input(VERTICES, optional=True, description="tracked vertices on valid frames, px")
    landmarks = Input(Array((68, 2), "float32"), optional=True,
                      description="the 68 landmarks of the latest detection (hold it with @latest), px")
    confidence = Input(CONFIDENCE, optional=True, description="per-feature-point tracking confidence")

    def open(self) -> None:
        self._file = self.run.output_path(self.params.csv).open("w", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(OPENFACE_HEADER)
        self._map: tuple[Mesh, LandmarkMap] | None = None

    def process(self, timestamp: int, frame: Frame, mesh: Mesh | None = None,
                vertices: np.ndarray | None = None, landmarks: np.ndarray | None = None,
                confidence: np.ndarray | None = None) -> None:
        if mesh is not None and landmarks is not None and (self._map is None or self._map[0] is not mesh):
            self._map = (mesh, map_points(mesh.vertices, mesh.triangles, landmarks, self.params.reach))
        valid = vertices is not None and self._map is not None
        points = carry(self._map[1], vertices, self._map[0].triangles) if valid else np.full((68, 2), np.nan)
        score = float(np.mean(confidence)) if valid and confidence is not None else float(valid)
        self._csv.writerow([frame.index + 1, f"{frame.time_s:.6f}", f"{score:.3f}", int(valid),
                            *(_cell(v) for v in points[:, 0]), *(_cell(v) for v in points[:, 1])])
        self._file.flush()
        if valid and self.params.pts_dir:
            name = Path(self.params.pts_dir) / f"frame_{frame.index:05d}.pts"
            write_pts(self.run.output_path(name), points)

    def close(self) -> None:
        self._file.close()


def _cell(value: float) -> str:
    return f"{value:.3f}" if np.isfinite(value) else "nan"
