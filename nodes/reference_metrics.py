"""ReferenceMetrics: a capture on a real clip scored against two reference trackers' landmarks.

Real clips have no ground truth; the reference file (see
:mod:`nodeflow_capture.evaluation.reference`) holds what two independent trackers found
on every frame, and their disagreement sets the scale. Per frame the NME of
the valid frames' feature points against the trackers' mean is collected;
at the end ``metrics.json`` gets ``nme`` (mean, median, p95, max over valid
frames), ``trackers_nme`` (mean, median), ``valid_share``,
``missed_face_frames`` (the trackers see a face, the capture says invalid),
``folded_valid_frames`` and ``per_frame_nme`` (``null`` where undefined).

YAML::

    score:
      type: ReferenceMetrics
      params: {reference: "${reference}"}
      inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices}
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from nodeflow_capture.capture.folds import folded
from nodeflow_capture.evaluation.reference import (
    load_reference,
    per_frame_json,
    percent,
    score_capture,
)
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.io.run_folder import METRICS_JSON
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import FRAME, MESH, VERTICES, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow import jsonfile
from nodeflow.cache import file_token
from nodeflow.node import Node
from nodeflow.ports import Input


class ReferenceMetrics(Node):
    """NME of the tracked feature points against reference landmarks, per frame and over the clip."""

    cacheable = False  # it writes its file on close: taken from the batch cache it would write none

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        reference: str = Field(..., description="reference landmarks .npz (dlib_landmarks, "
                               "mediapipe_landmarks, ..._found)")
        markup: str = Field("capture44", description="markup of the feature points")
        path: str = Field(METRICS_JSON, description="summary file in the run folder")

    frame = Input(FRAME, description="every frame (frames without vertices are invalid)")
    mesh = Input(MESH, optional=True, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, optional=True, description="tracked vertices on valid frames, px")

    def open(self) -> None:
        self._reference = load_reference(self.params.reference)
        self._markup = load_markup(self.params.markup)
        self._points: list[np.ndarray] = []
        self._valid: list[bool] = []
        self._folded = 0
        self._areas: tuple[Mesh, np.ndarray] | None = None

    def cache_token(self) -> str:
        return json.dumps(file_token(self.params.reference))

    def process(self, timestamp: int, frame: Frame, mesh: Mesh | None = None,
                vertices: np.ndarray | None = None) -> None:
        valid = mesh is not None and vertices is not None
        self._valid.append(valid)
        self._points.append(vertices[mesh.feature_index] if valid
                            else np.full((self._markup.size, 2), np.nan, np.float32))
        if valid:
            if self._areas is None or self._areas[0] is not mesh:
                self._areas = (mesh, signed_areas(mesh.vertices, mesh.triangles))
            self._folded += int(folded(vertices, mesh.triangles, self._areas[1]).any())

    def close(self) -> None:
        if not self._valid:
            return
        points, valid = np.stack(self._points), np.asarray(self._valid)
        if len(points) != self._reference.frames:
            self.run.report.append(f"reference: the clip has {len(points)} frames, the reference "
                                   f"{self._reference.frames}; not scored")
            return
        score = score_capture(points, valid, self._reference, self._markup)
        s = score.summary()
        doc: dict[str, Any] = {
            "frames": s["frames"], "valid_share": s["valid_frames"] / max(s["frames"], 1),
            "missed_face_frames": s["missed_face_frames"], "folded_valid_frames": self._folded,
            "nme": {"mean": s["nme_mean"], "median": s["nme_median"], "p95": s["nme_p95"],
                    "max": s["nme_max"]},
            "trackers_nme": {"mean": s["trackers_nme_mean"], "median": s["trackers_nme_median"]},
            "per_frame_nme": per_frame_json(score.capture),
            "reference": str(Path(self.params.reference)),
        }
        self._points = []
        if self.run.out_dir is not None:
            self.run.output_path(self.params.path).write_text(jsonfile.dumps(doc))

        self.run.report.append(
            f"reference: NME mean {percent(s['nme_mean'])}, p95 {percent(s['nme_p95'])}, worst valid frame "
            f"{percent(s['nme_max'])} (the trackers against each other {percent(s['trackers_nme_mean'])}); "
            f"{s['valid_frames']} of {s['frames']} frames valid, {self._folded} with a folded triangle")
