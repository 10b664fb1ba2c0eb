"""Landmarks68Writer: the 68 iBUG landmarks per frame, in the CSV layout OpenFace writes.

The landmarks of each detection (the first frame, every re-detection) are
tied to the capture mesh built on that frame (:mod:`nodeflow_capture.capture.landmark_map`)
and carried by the tracked vertices on the frames after it, so scripts
written for OpenFace's output read a capture directly::

    frame, timestamp, confidence, success, x_0, ..., x_67, y_0, ..., y_67

With ``fit`` (LandmarkAnchor's per-frame 68-landmark fit) the carried
landmarks are moved by the running mean of the fit's offset from them, as
LandmarkFusion moves the mesh (:mod:`nodeflow_capture.capture.fusion`: per
landmark, in the face's own frame): the detection's placement of each
landmark lasts no longer than the fit's disagreement with it — on
single_face the 24 landmarks that are not capture points were 5.5 % off
(NME, against the reference trackers) as carried and 2.3 % in the fit. Feed it
the tracked vertices (not LandmarkFusion's), so no offset is taken twice.

``frame`` counts from 1 as OpenFace's does; ``timestamp`` is in seconds;
``confidence`` is the mean tracking confidence of the feature points (0..1);
``success`` is 1 on valid frames; coordinates are pixels, ``nan`` where the
frame is invalid or the mesh does not carry the landmark. With ``pts_dir``
each valid frame's landmarks are also written as an iBUG ``.pts`` file.

YAML::

    landmarks: {type: Landmarks68Writer, inputs: {frame: src.frame, mesh: capture.mesh@latest,
                vertices: capture.vertices, landmarks: init.landmarks@latest,
                fit: capture.landmark_fit68, fit_confidence: capture.landmark_fit68_confidence,
                visibility: capture.visibility}}
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from nodeflow_capture.capture.fusion import fuse, trust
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
        rate: float = Field(0.2, ge=0, le=1, description="with fit: share of this frame's offset taken into "
                            "each landmark's running mean (0: the landmarks as carried)")
        covered_below: float = Field(0.25, gt=0, le=1, description="with fit and visibility: landmarks on "
                                     "less visible triangles update their mean in proportion")
        debias: bool = Field(False, description="the detection's landmarks are the convention (a user's "
                             "points): write them as carried")

    frame = Input(FRAME, description="every frame (frames without vertices are unsuccessful)")
    mesh = Input(MESH, optional=True, description="the capture mesh (hold it with @latest)")
    vertices = Input(VERTICES, optional=True, description="tracked vertices on valid frames, px")
    landmarks = Input(Array((68, 2), "float32"), optional=True,
                      description="the 68 landmarks of the latest detection (hold it with @latest), px")
    confidence = Input(CONFIDENCE, optional=True, description="per-feature-point tracking confidence")
    fit = Input(Array((68, 2), "float32"), optional=True,
                description="the per-frame 68-landmark fit (LandmarkAnchor.fit68), px")
    fit_confidence = Input(CONFIDENCE, optional=True, description="its confidence per landmark, 0..1")
    visibility = Input(CONFIDENCE, optional=True, description="per-vertex visibility, 0..1 (LMMeshTracker)")

    def open(self) -> None:
        self._file = self.run.output_path(self.params.csv).open("w", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(OPENFACE_HEADER)
        self._map: tuple[Mesh, LandmarkMap] | None = None

    def process(self, timestamp: int, frame: Frame, mesh: Mesh | None = None,
                vertices: np.ndarray | None = None, landmarks: np.ndarray | None = None,
                confidence: np.ndarray | None = None, fit: np.ndarray | None = None,
                fit_confidence: np.ndarray | None = None, visibility: np.ndarray | None = None) -> None:
        if mesh is not None and landmarks is not None and (self._map is None or self._map[0] is not mesh):
            self._map = (mesh, map_points(mesh.vertices, mesh.triangles, landmarks, self.params.reach))
            self._shape = carry(self._map[1], mesh.vertices, mesh.triangles)
            self._mean = np.zeros(68, complex)
        valid = vertices is not None and self._map is not None
        points = carry(self._map[1], vertices, self._map[0].triangles) if valid else np.full((68, 2), np.nan)
        if valid and self.params.rate > 0 and not self.params.debias:
            points = self._fused(points, fit, fit_confidence, visibility)
        score = float(np.mean(confidence)) if valid and confidence is not None else float(valid)
        self._csv.writerow([frame.index + 1, f"{frame.time_s:.6f}", f"{score:.3f}", int(valid),
                            *(_cell(v) for v in points[:, 0]), *(_cell(v) for v in points[:, 1])])
        self._file.flush()
        if valid and self.params.pts_dir:
            name = Path(self.params.pts_dir) / f"frame_{frame.index:05d}.pts"
            write_pts(self.run.output_path(name), points)

    def _fused(self, points: np.ndarray, fit: np.ndarray | None, fit_confidence: np.ndarray | None,
               visibility: np.ndarray | None) -> np.ndarray:
        """(68, 2) the carried ``points`` moved by the running mean offsets, this frame's ``fit`` taken in."""
        mesh, landmark_map = self._map
        carried = landmark_map.carried
        if carried.sum() < 3:
            return points
        estimate = seen = None
        weight = np.ones(68)
        if fit is not None and len(fit) == 68:
            estimate = np.asarray(fit, np.float64)
            weight = np.isfinite(estimate).all(axis=1).astype(np.float64)
            estimate = np.where(weight[:, None] > 0, estimate, points)
            if visibility is not None and len(visibility) == mesh.n_vertices:
                tri = np.maximum(landmark_map.triangle, 0)
                seen = np.asarray(visibility, np.float64)[mesh.triangles[tri]].mean(axis=1)
            weight *= trust(68, fit_confidence, seen, self.params.covered_below)
            estimate = estimate[carried]
        self._mean[carried], offsets = fuse(self._mean[carried], points[carried], estimate,
                                            self._shape[carried], weight[carried], self.params.rate)
        out = points.copy()
        out[carried] += offsets
        return out

    def close(self) -> None:
        self._file.close()


def _cell(value: float) -> str:
    return f"{value:.3f}" if np.isfinite(value) else "nan"
