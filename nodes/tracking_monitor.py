"""TrackingMonitor: per-frame validity, loss declaration, and the re-detection request.

A frame is valid only when every check passes; the first that fails
declares the face lost:

* the median forward–backward confidence of the LK feature points falls
  below ``min_confidence`` (after a cut LK cannot track back to where it
  started);
* with the mesh tracker's per-vertex ``visibility``: fewer than
  ``min_visible`` of the vertices are visible (their triangles match the
  reference) — a cut, or a face covered for the most part; a hand over the
  mouth leaves the face valid, its covered vertices marked by their
  visibility. Without it, the photometric residual (per reference pixel,
  after the gain/bias fit) jumping above ``ratio`` times its median over the
  last ``window`` valid frames (and the absolute ``floor``): expressions
  raise it gradually, a cut at once;
* a triangle of the mesh is folded (inverted against its reference
  orientation): the mesh is no longer a map of the face;
* the tracked feature points and the per-frame landmark estimate
  (``anchor``, LandmarkAnchor) disagree: the median point distance exceeds
  ``max_disagreement`` times the estimate's RMS radius — the mesh has left
  the face the landmark fit sees. With ``anchor_confidence`` only the points
  the estimate trusts at least half are compared: on a turned face the fit
  puts its contour points on the silhouette, not on the skin the mesh follows;
  with ``visibility`` only the points whose vertices are visible (the fit of a
  covered point is a guess); all of them when fewer than a quarter remain;
* the landmark fit's ``anchor_score`` exceeds ``max_anchor_score``: what the
  mesh covers does not look like a face (the periodic face check). With
  ``anchor_point_scores`` and ``visibility`` the score is the mean over the
  feature points whose vertices clearly match (visibility ≥
  ``face_check_visibility``): a hand over the mouth makes the mouth's patches
  unlike a face, not the face under the mesh — and the edge of a hand whose
  colour is close to the skin's is only half marked (the 3D hand clip was
  declared "no face" at frame 79 with the points of visibility ≥ 0.5).

A lost face stays lost until a new mesh arrives (a re-detection): frames in
between are invalid and their vertices are withheld, never invented.
``lost`` feeds the detector's ``redetect`` through a back edge; ``reason``
says which check failed (empty on valid frames).

YAML::

    monitor:
      type: TrackingMonitor
      inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, residual: lm.residual,
               confidence: lk.confidence, anchor: anchor.anchor, anchor_score: anchor.score}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.folds import folded
from nodeflow_capture.geometry import median_distance, rms_radius, signed_areas
from nodeflow_capture.types import CONFIDENCE, MESH, POINTS, VERTICES, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value


def visible_score(point_scores: np.ndarray, visibility: np.ndarray, clear: float = 0.8,
                  least: float = 0.25) -> float:
    """Mean of the (H,) per-point fit scores over the points with visibility ≥ ``clear`` (H,).

    All points count when fewer than ``least`` of them are that visible (the
    visibility check judges that frame).
    """
    scores = np.asarray(point_scores, np.float64)
    seen = np.asarray(visibility) >= clear
    return float(scores[seen].mean() if seen.mean() >= least else scores.mean())


class TrackingMonitor(Node):
    """Declares frames valid or the face lost from the tracker's residual and LK confidence."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        ratio: float = Field(8.0, gt=1, description="lost when residual > ratio x recent median")
        floor: float = Field(100.0, ge=0, description="residuals below this never mean lost, gray²")
        min_confidence: float = Field(0.3, ge=0, le=1, description="lost when median LK confidence is lower")
        window: int = Field(5, ge=1, description="recent valid frames whose residual median is the baseline")
        max_disagreement: float = Field(0.12, gt=0, description="lost when the median distance between the "
                                        "feature vertices and the landmark estimate exceeds this share "
                                        "of the estimate's RMS radius")
        max_anchor_score: float = Field(1.2, gt=0, description="lost when the landmark fit's score is "
                                        "higher (no face under the mesh)")
        folds: bool = Field(True, description="lost when a triangle is folded (inverted)")
        min_visible: float = Field(0.4, ge=0, le=1, description="lost when fewer of the vertices are "
                                   "visible (visibility ≥ 0.5)")
        face_check_visibility: float = Field(0.8, ge=0, le=1, description="the face check scores the "
                                             "feature points at least this visible (with "
                                             "anchor_point_scores and visibility)")

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices, px")
    residual = Input(Value(float), description="tracker residual, gray levels²")
    confidence = Input(CONFIDENCE, optional=True, description="LK confidence per feature point")
    anchor = Input(POINTS, optional=True, description="the per-frame landmark estimate, px (LandmarkAnchor)")
    anchor_score = Input(Value(float), optional=True, description="its fit score (LandmarkAnchor.score)")
    anchor_confidence = Input(CONFIDENCE, optional=True, description="per anchor point, 0..1 "
                              "(LandmarkAnchor.confidence): the disagreement is measured on the points "
                              "trusted at least half")
    anchor_point_scores = Input(CONFIDENCE, optional=True, description="the fit's score per anchor point "
                                "(LandmarkAnchor.point_scores): with visibility, the face check scores the "
                                "visible points only")
    visibility = Input(CONFIDENCE, optional=True, description="per-vertex visibility, 0..1 (LMMeshTracker)")
    valid_vertices = Output(VERTICES, description="the vertices, on valid frames only")
    valid = Output(Value(bool), description="whether this frame's mesh is trusted")
    lost = Output(Value(bool), description="true from the frame the face is lost until a new mesh")
    reason = Output(Value(str), description="the check that failed ('' on valid frames)")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._mesh: Mesh | None = None
        self._history: list[float] = []
        self._lost = False

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray, residual: float,
                confidence: np.ndarray | None = None, anchor: np.ndarray | None = None,
                anchor_score: float | None = None, visibility: np.ndarray | None = None,
                anchor_confidence: np.ndarray | None = None,
                anchor_point_scores: np.ndarray | None = None) -> dict[str, Any]:
        p = self.params
        if mesh is not self._mesh:
            self._mesh, self._history, self._lost = mesh, [], False
            self._areas = signed_areas(mesh.vertices, mesh.triangles)
        reason = ""
        if not self._lost:
            if anchor_point_scores is not None and visibility is not None:
                anchor_score = visible_score(anchor_point_scores, np.asarray(visibility)[mesh.feature_index],
                                             p.face_check_visibility)
            reason = self._failed_check(mesh, vertices, residual, confidence, anchor, anchor_score,
                                        visibility, anchor_confidence)
            if reason:
                self._lost = True
            elif residual > 0:
                self._history = [*self._history[-(p.window - 1):], residual]
        out: dict[str, Any] = {"valid": not self._lost, "lost": self._lost, "reason": reason}
        if not self._lost:
            out["valid_vertices"] = vertices
        return out

    def _failed_check(self, mesh: Mesh, vertices: np.ndarray, residual: float,
                      confidence: np.ndarray | None, anchor: np.ndarray | None,
                      anchor_score: float | None, visibility: np.ndarray | None,
                      anchor_confidence: np.ndarray | None = None) -> str:
        """The name of the first check this frame fails, or ''."""
        p = self.params
        if not np.isfinite(vertices).all():
            return "vertices not finite"
        if visibility is not None:
            if float(np.mean(np.asarray(visibility) >= 0.5)) < p.min_visible:
                return "most of the mesh does not match the face"
        else:
            baseline = float(np.median(self._history)) if self._history else None
            if baseline is not None and residual > max(p.ratio * baseline, p.floor):
                return "photometric residual jumped"
        if confidence is not None and float(np.median(confidence)) < p.min_confidence:
            return "feature points lost by LK"
        if p.folds and folded(vertices, mesh.triangles, self._areas).any():
            return "folded triangle"
        if anchor is not None and len(anchor) == len(mesh.feature_index):
            trusted = np.ones(len(anchor), bool)
            if anchor_confidence is not None and len(anchor_confidence) == len(anchor):
                trusted = np.asarray(anchor_confidence) >= 0.5
            if visibility is not None:
                trusted &= np.asarray(visibility)[mesh.feature_index] >= 0.5
            if trusted.sum() < len(anchor) // 4:
                trusted[:] = True
            gap = median_distance(vertices[mesh.feature_index][trusted], anchor[trusted])
            if gap > p.max_disagreement * rms_radius(anchor):
                return "tracked features and landmark fit disagree"
        if anchor_score is not None and anchor_score > p.max_anchor_score:
            return "no face under the mesh (landmark fit score)"
        return ""
