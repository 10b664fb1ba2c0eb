"""CaptureWriter: the capture's outputs — ``capture.npz``, a per-frame CSV, an overlay MP4.

``capture.npz`` holds ``vertices (T, V, 2) float32`` px (NaN on invalid
frames), ``triangles (F, 3)``, ``feature_points (T, H, 2)``, ``valid (T,)``,
``frame_index (T,)``, ``time_s (T,)``, ``timestamp_us (T,)``,
``reference_vertices (V, 2)`` and ``feature_index (H,)``; when
connected, ``vertex_error (T, V)`` (px, against ground truth) and
``feature_confidence (T, H)`` (the LK tracker's, 0..1), ``visibility (T, V)``
(0..1, the mesh tracker's: low where the face is covered or does not match
its reference; drawn orange in the overlay) and ``landmark_fit (T, H, 2)``
(px, the per-frame landmark estimate, on every frame it was made — also
invalid ones), ``lost_reason (T,)`` (the tracking monitor's reason on the frame
the face was declared lost, '' elsewhere; present when the face was lost);
for a stereo capture
``vertices3d (T, V, 3) float32`` (mm, left camera frame) and
``reprojection_error (T, V)`` (px), and a PLY of the 3D mesh per frame
(``capture3d/frame_00000.ply``). The CSV has one row
per frame (``frame, time_s, valid, x0, y0, ...`` of the feature points, like
OpenFace's). ``overlay.mp4`` is the input video with the mesh and the feature
points drawn, ``source.mp4`` the input frames as they were (for the viewer).
Per-frame arrays are spilled to disk as the run goes and streamed into the
``.npz`` at the end, so memory does not grow with the clip.

A frame is valid when the tracker produced vertices for it; frames without
(lost face) are written as invalid, never filled in.

YAML::

    out:
      type: CaptureWriter
      inputs: {frame: src.frame, mesh: mesh.mesh@latest, vertices: lm.vertices}
"""

from __future__ import annotations

import csv
from typing import Any

import cv2
import numpy as np
from nodeflow_capture.io.overlay import draw_mesh
from nodeflow_capture.io.run_folder import CAPTURE3D_DIR, CAPTURE_CSV, CAPTURE_NPZ, OVERLAY_MP4, SOURCE_MP4
from nodeflow_capture.io.run_folder import CaptureKeys as K
from nodeflow_capture.io.spill import FrameLog, OptionalRows, SpillArray, spill_folder, write_npz
from nodeflow_capture.io.video import CODEC_DESCRIPTION, Codec, FrameWriter
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.mesh_io import write_ply
from nodeflow_capture.types import CONFIDENCE, FRAME, MESH, POINTS, VERTICES, VERTICES3D, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Value

# Per-frame arrays that are in capture.npz only when their inputs are connected.
OPTIONAL = (K.VERTEX_ERROR, K.FEATURE_CONFIDENCE, K.VISIBILITY, K.VERTICES3D, K.REPROJECTION_ERROR,
            K.LANDMARK_FIT)


class CaptureWriter(Node):
    """Write capture.npz, capture.csv and an overlay MP4 of the tracked mesh."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        npz: str = Field(CAPTURE_NPZ, description="arrays file in the run folder")
        csv: str | None = Field(CAPTURE_CSV, description="per-frame CSV (null: none)")
        video: str | None = Field(OVERLAY_MP4, description="overlay video (null: none)")
        source_video: str | None = Field(SOURCE_MP4, description="the input frames as a video (null: none)")
        codec: Codec = Field("h264", description=CODEC_DESCRIPTION)
        mesh3d: str | None = Field(CAPTURE3D_DIR, description="folder of per-frame 3D PLYs (null: none)")
        markup: str = Field("capture44", description="markup of the feature points (CSV columns)")

    frame = Input(FRAME, description="every frame (frames without vertices are invalid)")
    mesh = Input(MESH, optional=True, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, optional=True, description="tracked vertices, px")
    vertex_error = Input(CONFIDENCE, optional=True, description="per-vertex error against ground truth, px")
    confidence = Input(CONFIDENCE, optional=True, description="per-feature-point tracking confidence")
    vertices3d = Input(VERTICES3D, optional=True, description="triangulated vertices, mm")
    reprojection_error = Input(CONFIDENCE, optional=True, description="per-vertex reprojection error, px")
    visibility = Input(CONFIDENCE, optional=True, description="per-vertex visibility, 0..1")
    anchor = Input(POINTS, optional=True, description="the per-frame landmark estimate, px")
    reason = Input(Value(str), optional=True, description="why the frame is invalid (TrackingMonitor)")

    def open(self) -> None:
        folder = spill_folder(self.run.out_dir)
        self._vertices = SpillArray(folder, np.float32)
        self._optional = {name: OptionalRows(folder) for name in OPTIONAL}
        self._source = FrameWriter(self.run, self.params.source_video, codec=self.params.codec)
        self._overlay = FrameWriter(self.run, self.params.video, codec=self.params.codec)
        self._log = FrameLog()
        self._reasons: list[str] = []
        self._mesh: Mesh | None = None
        self._csv_file = None
        self._csv = None
        if self.params.csv:
            n = load_markup(self.params.markup).size
            self._csv_file = self.run.output_path(self.params.csv).open("w", newline="")
            self._csv = csv.writer(self._csv_file)
            self._csv_width = 2 * n
            self._csv.writerow(["frame", "time_s", "valid", "confidence",
                                *(f"{a}_{i}" for i in range(n) for a in "xy")])

    def process(self, timestamp: int, frame: Frame, mesh: Mesh | None = None,
                vertices: np.ndarray | None = None, vertex_error: np.ndarray | None = None,
                confidence: np.ndarray | None = None, vertices3d: np.ndarray | None = None,
                reprojection_error: np.ndarray | None = None, visibility: np.ndarray | None = None,
                anchor: np.ndarray | None = None, reason: str | None = None) -> None:
        self._source.write(frame.bgr, frame.index, frame.fps)
        if mesh is not None and self._mesh is None:
            for _ in range(len(self._log)):
                self._vertices.append(np.full((mesh.n_vertices, 2), np.nan, np.float32))
        if mesh is not None:
            if self._mesh is not None and mesh.n_vertices != self._mesh.n_vertices:
                raise UserError(f"the mesh changed from {self._mesh.n_vertices} to {mesh.n_vertices} "
                                "vertices mid-clip; capture.npz needs one topology (Delaunay rebuild: false)")
            self._mesh = mesh
        valid = vertices is not None and mesh is not None
        if self._mesh is not None:
            missing = np.full((self._mesh.n_vertices, 2), np.nan, np.float32)
            self._vertices.append(vertices if valid else missing)
        stereo = valid and vertices3d is not None
        rows = {K.VERTEX_ERROR: vertex_error, K.FEATURE_CONFIDENCE: confidence, K.VISIBILITY: visibility,
                K.VERTICES3D: vertices3d, K.REPROJECTION_ERROR: reprojection_error if stereo else None}
        for name, row in rows.items():
            self._optional[name].append(row if valid else None)
        self._optional[K.LANDMARK_FIT].append(anchor)
        self._reasons.append(reason or "")
        if stereo and self.params.mesh3d:
            path = self.run.output_path(f"{self.params.mesh3d}/frame_{frame.index:05d}.ply")
            write_ply(path, vertices3d, self._mesh.triangles, None)
        self._log.append(frame, valid, timestamp)
        features = vertices[self._mesh.feature_index] if valid else None
        if self._csv is not None:
            cells = ["nan"] * self._csv_width if features is None else [f"{v:.3f}" for v in features.ravel()]
            score = float(np.mean(confidence)) if valid and confidence is not None else float(valid)
            self._csv.writerow([frame.index, f"{frame.time_s:.6f}", int(valid), f"{score:.3f}", *cells])
            self._csv_file.flush()
        if self.params.video:
            if valid:
                img = draw_mesh(frame.bgr, vertices, self._mesh.triangles, features, visibility=visibility)
            else:
                img = frame.bgr.copy()
                cv2.putText(img, "no face", (12, 32), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (40, 40, 255), 2,
                            cv2.LINE_AA)
            self._overlay.write(img, frame.index, frame.fps)

    def close(self) -> None:
        try:
            self._overlay.close()
            self._source.close()
            if self._csv_file is not None:
                self._csv_file.close()
            if len(self._log):
                arrays: dict[str, Any] = self._log.arrays(timestamps=True)
                if any(self._reasons):
                    arrays[K.LOST_REASON] = np.asarray(self._reasons, dtype=str)
                valid = arrays[K.VALID]
                spilled = {}
                if self._mesh is not None:
                    arrays.update({K.TRIANGLES: self._mesh.triangles,
                                   K.REFERENCE_VERTICES: self._mesh.vertices,
                                   K.FEATURE_INDEX: self._mesh.feature_index})
                    spilled = {K.VERTICES: (self._vertices, None),
                               K.FEATURE_POINTS: (self._vertices, self._mesh.feature_index)}
                    spilled.update({name: (rows.spill, None) for name, rows in self._optional.items()
                                    if rows.spill is not None})
                write_npz(self.run.output_path(self.params.npz), arrays, spilled)
                self.run.report.append(f"capture: {int(valid.sum())} of {len(valid)} frames valid")
        finally:
            self._vertices.close()
            for rows in self._optional.values():
                rows.close()
