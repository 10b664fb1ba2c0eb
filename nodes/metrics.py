"""Metrics: tracking accuracy against ground truth, jitter and drift — in constant memory.

Per frame: the error of every vertex and feature point against the true
positions (``truth`` maps the mesh's reference vertices into the frame). At
the end of the run: median and 95th percentile over all frames (from
streaming histograms with 0.0005 px bins, so memory does not grow with the
clip), NME (feature error normalised by the distance between the outer eye
corners), jitter (mean norm of the second difference of the tracked
trajectories), drift (median error over the last tenth of the clip divided
by the median error at frames 5–15; also the last frame's over frame 10's),
the error of the vertices far from every feature point (at least a
quarter of the eye-corner distance away: cheeks, forehead) and, with
``covered`` (a synthetic clip's occluder pixels), how the vertices the
occluder covered come back after it leaves (``occlusion_recovery``: their
median and p95 error 10 frames after, the frames their median takes to be
within 1 px; those the camera sees, where the truth says which), written to
``metrics.json`` and reported, with the frames whose mesh has a folded (inverted)
triangle (``folded_valid_frames``). Without ground truth only jitter and folds
are computed. The truth maps the first frame's points, so only the first mesh
is scored against it: the frames of a mesh built later (a re-detection) count
for folds and jitter, and as ``frames_not_scored``.

YAML::

    metrics:
      type: Metrics
      inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, truth: src.truth}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.folds import folded
from nodeflow_capture.evaluation.histogram import ErrorHistogram, drift, last_vs_frame10
from nodeflow_capture.evaluation.recovery import OcclusionRecovery, covered_points
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.io.run_folder import METRICS_JSON
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import CONFIDENCE, MESH, VERTICES, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow import jsonfile
from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output, Value


class Metrics(Node):
    """Vertex and feature-point error against ground truth (median, p95, NME), jitter, drift."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        markup: str = Field("capture44", description="markup (names the outer eye corners)")
        path: str = Field(METRICS_JSON, description="summary file in the run folder")
        name: str = Field("mesh", description="label of this tracker in the report")

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices, px")
    truth = Input(Value(object), optional=True, description="ground truth: .map(points0)")
    covered = Input(Array(("H", "W"), "bool"), optional=True, description="the occluder's pixels this "
                    "frame (a synthetic source's covered): the recovery of the vertices it covers")
    vertex_error = Output(CONFIDENCE, description="per-vertex error this frame, px")

    def open(self) -> None:
        entries = load_markup(self.params.markup).entries
        self._eyes = [entries.index(36), entries.index(45)]
        self._mesh: Mesh | None = None
        self._recent: list[np.ndarray] = []
        self._jitter_sum, self._jitter_n, self._frames = 0.0, 0, 0
        self._folded, self._areas = 0, np.zeros(0)
        self._all, self._feat, self._far = ErrorHistogram(), ErrorHistogram(), ErrorHistogram()
        self._visible, self._hidden = ErrorHistogram(), ErrorHistogram()
        self._per_frame: list[float] = []
        self._iod: list[float] = []
        self._recovery: OcclusionRecovery | None = None
        self._first_mesh: Mesh | None = None
        self._unscored = 0

    def _far_vertices(self, mesh: Mesh) -> np.ndarray:
        ref = mesh.vertices.astype(np.float64)
        eyes = ref[mesh.feature_index[self._eyes]]
        iod = float(np.linalg.norm(eyes[0] - eyes[1]))
        gap = np.linalg.norm(ref[:, None] - ref[None, mesh.feature_index], axis=-1).min(axis=1)
        return gap >= 0.25 * iod

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray,
                truth: Any = None, covered: np.ndarray | None = None) -> dict[str, Any] | None:
        if self._mesh is None:
            self._far_mask = self._far_vertices(mesh)
            self._first_mesh = mesh
        if mesh is not self._mesh:
            self._areas = signed_areas(mesh.vertices, mesh.triangles)
            self._recent = []  # a new mesh (a re-detection): its trajectories start here
        self._mesh = mesh
        self._frames += 1
        v = np.asarray(vertices, np.float64)
        self._folded += int(folded(v, mesh.triangles, self._areas).any())
        self._recent = [*self._recent[-2:], v]
        if len(self._recent) == 3:
            a, b, c = self._recent
            self._jitter_sum += float(np.linalg.norm(c - 2 * b + a, axis=1).mean())
            self._jitter_n += 1
        eyes = v[mesh.feature_index[self._eyes]]
        self._iod.append(float(np.linalg.norm(eyes[0] - eyes[1])))
        if truth is None:
            return None
        if mesh is not self._first_mesh:
            self._unscored += 1  # the truth maps frame-0 points; a later mesh's vertices are not
            return None
        true = truth.map(mesh.vertices)
        error = np.linalg.norm(v - true, axis=1).astype(np.float32)
        seen = None
        if hasattr(truth, "visible"):
            seen = truth.visible(mesh.vertices.astype(np.float64))
            self._visible.add(error[seen])
            self._hidden.add(error[~seen])
        if covered is not None:
            if self._recovery is None:
                self._recovery = OcclusionRecovery(mesh.n_vertices)
            self._recovery.add(getattr(truth, "t", self._frames - 1),
                               error if seen is None else np.where(seen, error, np.nan),
                               covered_points(covered, true))
        self._all.add(error)
        self._feat.add(error[mesh.feature_index])
        self._far.add(error[self._far_mask])
        self._per_frame.append(float(np.nanmedian(error)) if np.isfinite(error).any() else float("nan"))
        return {"vertex_error": error}

    def summary(self) -> dict[str, Any]:
        """The figures of the run so far."""
        out: dict[str, Any] = {
            "frames": self._frames,
            "folded_valid_frames": self._folded,
            "jitter_px": self._jitter_sum / self._jitter_n if self._jitter_n else float("nan"),
        }
        if self._per_frame:
            per_frame = np.asarray(self._per_frame)
            iod = float(np.median(self._iod))
            feat = self._feat.summary()
            out.update({
                "vertex_error_px": self._all.summary(),
                "vertex_error_histogram": self._all.coarse(),
                "far_vertex_error_px": self._far.summary(),
                "far_vertices": int(self._far_mask.sum()),
                "feature_error_px": feat,
                "nme_feature": feat["median"] / iod if iod > 0 else float("nan"),
                "interocular_px": iod,
                "drift": drift(per_frame),
                "last_vs_frame10": last_vs_frame10(per_frame),
                "late_error_px": float(np.median(per_frame[-max(len(per_frame) // 10, 1):])),
                "per_frame_median_px": per_frame.round(4).tolist(),
            })
            if self._unscored:
                out["frames_not_scored"] = self._unscored
            if self._recovery is not None and (recovery := self._recovery.summary()) is not None:
                out["occlusion_recovery"] = recovery
            if self._visible.n or self._hidden.n:
                out["visible_vertex_error_px"] = self._visible.summary()
                out["hidden_vertex_error_px"] = self._hidden.summary()
        return out

    def close(self) -> None:
        s = self.summary()
        if self.run.out_dir is not None:
            self.run.output_path(self.params.path).write_text(jsonfile.dumps(s))
        if "vertex_error_px" in s:
            v, f = s["vertex_error_px"], s["feature_error_px"]
            self.run.report.append(
                f"{self.params.name}: vertex error median {v['median']:.3f} px, p95 {v['p95']:.3f} px; "
                f"feature points median {f['median']:.3f} px (NME {s['nme_feature']:.4f}); "
                f"last/frame-10 error {s['last_vs_frame10']:.2f}x; jitter {s['jitter_px']:.3f} px "
                f"over {s['frames']} frames")
        elif s["frames"]:
            self.run.report.append(f"{self.params.name}: jitter {s['jitter_px']:.3f} px over "
                                   f"{s['frames']} frames (no ground truth)")
