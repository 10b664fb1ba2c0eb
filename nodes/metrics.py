"""Metrics: tracking accuracy against ground truth, jitter and drift.

Per frame: the error of every vertex and feature point against the true
positions (``truth`` maps the mesh's reference vertices into the frame).
At the end of the run: median and 95th percentile over all frames, NME
(feature error normalised by the distance between the outer eye corners),
jitter (mean norm of the second difference of the tracked trajectories) and
drift (median error over the last tenth of the clip divided by the median
error at frames 5–15; also the last frame's over frame 10's), and the error
of the vertices far from every feature point (at least a quarter of the
eye-corner distance away: cheeks, forehead), written to ``metrics.json``
and reported. Without ground truth only jitter is computed.

YAML::

    metrics:
      type: Metrics
      inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, truth: src.truth}
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.markup import load_markup
from nodes.spill import SpillArray, spill_folder
from nodes.types import CONFIDENCE, MESH, VERTICES, Mesh


def error_summary(errors: np.ndarray) -> dict[str, float]:
    """Median, p95 and max of an error array (px), NaN-free."""
    e = np.asarray(errors, np.float64)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"median": float("nan"), "p95": float("nan"), "max": float("nan")}
    return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)), "max": float(e.max())}


def jitter(trajectories: np.ndarray) -> float:
    """Mean norm of the second temporal difference of (T, N, 2) trajectories, px/frame²."""
    t = np.asarray(trajectories, np.float64)
    if len(t) < 3:
        return float("nan")
    acc = t[2:] - 2 * t[1:-1] + t[:-2]
    return float(np.nanmean(np.linalg.norm(acc, axis=-1)))


def last_vs_frame10(per_frame_median: np.ndarray) -> float:
    """Median vertex error at the last frame / at frame 10 (the issue's drift figure)."""
    e = np.asarray(per_frame_median, np.float64)
    return float(e[-1] / e[10]) if len(e) > 11 and e[10] > 0 else float("nan")


def drift(per_frame_median: np.ndarray) -> float:
    """Median error over the last tenth of the frames / median error at frames 5–15."""
    e = np.asarray(per_frame_median, np.float64)
    if len(e) < 20:
        return float("nan")
    early = np.nanmedian(e[5:16])
    late = np.nanmedian(e[-max(len(e) // 10, 1):])
    return float(late / early) if early > 0 else float("nan")


class Metrics(Node):
    """Vertex and feature-point error against ground truth (median, p95, NME), jitter, drift."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        markup: str = Field("capture44", description="markup (names the outer eye corners)")
        path: str = Field("metrics.json", description="summary file in the run folder")
        name: str = Field("mesh", description="label of this tracker in the report")

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices, px")
    truth = Input(Value(object), optional=True, description="ground truth: .map(points0)")
    vertex_error = Output(CONFIDENCE, description="per-vertex error this frame, px")

    def open(self) -> None:
        folder = spill_folder(self.run.out_dir)
        self._tracks = SpillArray(folder, np.float32)
        self._errors = SpillArray(folder, np.float32)
        self._mesh: Mesh | None = None
        markup = load_markup(self.params.markup)
        entries = markup.entries
        self._eyes = (entries.index(36), entries.index(45))

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray,
                truth: Any = None) -> dict[str, Any] | None:
        if self._mesh is not None and mesh.n_vertices != self._mesh.n_vertices:
            return None
        self._mesh = mesh
        self._tracks.append(vertices)
        if truth is None:
            return None
        error = np.linalg.norm(vertices - truth.map(mesh.vertices), axis=1).astype(np.float32)
        self._errors.append(error)
        return {"vertex_error": error}

    def summary(self) -> dict[str, Any]:
        """The figures of the run so far."""
        tracks = self._tracks.read()
        out: dict[str, Any] = {"frames": len(tracks), "jitter_px": jitter(tracks)}
        errors = self._errors.read()
        if len(errors) and self._mesh is not None:
            feat = errors[:, self._mesh.feature_index]
            eyes = np.asarray(tracks)[:, self._mesh.feature_index[list(self._eyes)]]
            iod = float(np.median(np.linalg.norm(eyes[:, 0] - eyes[:, 1], axis=-1)))
            ref = self._mesh.vertices.astype(np.float64)
            gap = np.linalg.norm(ref[:, None] - ref[None, self._mesh.feature_index], axis=-1).min(axis=1)
            far = gap >= 0.25 * iod
            out.update({
                "vertex_error_px": error_summary(errors),
                "far_vertex_error_px": error_summary(errors[:, far]),
                "far_vertices": int(far.sum()),
                "feature_error_px": error_summary(feat),
                "nme_feature": float(np.median(feat) / iod) if iod > 0 else float("nan"),
                "interocular_px": iod,
                "drift": drift(np.median(errors, axis=1)),
                "last_vs_frame10": last_vs_frame10(np.median(errors, axis=1)),
                "late_error_px": float(np.median(errors[-max(len(errors) // 10, 1):])),
                "per_frame_median_px": np.median(errors, axis=1).round(4).tolist(),
            })
        return out

    def close(self) -> None:
        if getattr(self, "_tracks", None) is None:
            return
        try:
            s = self.summary()
            if self.run.out_dir is not None:
                self.run.output_path(self.params.path).write_text(json.dumps(s, indent=2))
            if "vertex_error_px" in s:
                v, f = s["vertex_error_px"], s["feature_error_px"]
                self.run.report.append(
                    f"{self.params.name}: vertex error median {v['median']:.3f} px, p95 {v['p95']:.3f} px; "
                    f"feature points median {f['median']:.3f} px (NME {s['nme_feature']:.4f}); "
                    f"drift {s['drift']:.2f}x; jitter {s['jitter_px']:.3f} px over {s['frames']} frames")
            elif s["frames"]:
                self.run.report.append(f"{self.params.name}: jitter {s['jitter_px']:.3f} px over "
                                       f"{s['frames']} frames (no ground truth)")
        finally:
            self._tracks.close()
            self._errors.close()
            self._tracks = None
