"""LandmarkFusion: the tracked mesh placed where the per-frame landmark estimate puts the face.

The mesh tracker's feature vertices stay on the skin they started on; the
landmark fit of that first frame (or of a re-detection) decides where that is,
and its error lasts the whole track. The per-frame landmark estimate
(LandmarkAnchor) has no lasting error but jitters. This node keeps, per
feature point, the running mean of the estimate's offset from the tracked
point in the face's own frame (:mod:`nodeflow_capture.capture.fusion`: it turns
and scales with the head) and moves the mesh by it — the feature vertices by
their offsets, the others harmonically (the Laplacian guess's interpolation),
shortened where it would fold a triangle. The tracking itself is untouched
(the node is downstream of it); the output has the tracker's smoothness and
the estimate's placement.

Points the estimate trusts less (LandmarkAnchor's confidence: the contour,
points its fit finds covered) and points whose vertex is covered
(``visibility`` below ``covered_below``: the fit there is a guess) update
their mean less, or not at all. A new mesh (a re-detection) starts again from
no offset. Graphs whose first-frame points are the convention (ground truth, a
user's corrected points: ``debias``) pass the vertices through.

YAML::

    fusion:
      type: LandmarkFusion
      inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, anchor: capture.landmark_fit,
               anchor_confidence: capture.landmark_confidence, visibility: capture.visibility}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.folds import limit_step
from nodeflow_capture.capture.fusion import fuse, trust
from nodeflow_capture.capture.harmonic import HarmonicSolver
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.types import CONFIDENCE, MESH, POINTS, VERTICES, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class LandmarkFusion(Node):
    """Moves the tracked vertices by the running mean offset of the per-frame landmark estimate."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        rate: float = Field(0.2, ge=0, le=1, description="share of this frame's offset taken into the "
                            "running mean per frame (0: the vertices as tracked)")
        covered_below: float = Field(0.25, gt=0, le=1, description="points whose vertex is less visible "
                                     "update their mean in proportion, not at all at 0 (the estimate of a "
                                     "covered point is a guess; an expression's change of appearance "
                                     "leaves most vertices of a real face at 0.3-0.9)")
        debias: bool = Field(False, description="the first-frame points are the convention (ground truth, "
                             "corrected points): pass the vertices through")

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices on valid frames, px")
    anchor = Input(POINTS, optional=True, description="the per-frame landmark estimate, px (LandmarkAnchor)")
    anchor_confidence = Input(CONFIDENCE, optional=True, description="its confidence per point, 0..1")
    visibility = Input(CONFIDENCE, optional=True, description="per-vertex visibility, 0..1 (LMMeshTracker)")
    fused = Output(VERTICES, description="the vertices moved by the mean offsets, px")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._mesh: Mesh | None = None

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray, anchor: np.ndarray | None = None,
                anchor_confidence: np.ndarray | None = None,
                visibility: np.ndarray | None = None) -> dict[str, Any]:
        p = self.params
        if p.debias or p.rate == 0:
            return {"fused": vertices}
        fi = mesh.feature_index
        if mesh is not self._mesh:
            self._mesh = mesh
            self._shape = mesh.vertices[fi].astype(np.float64)
            self._mean = np.zeros(len(fi), complex)
            self._solver = HarmonicSolver(mesh)
            self._areas = signed_areas(mesh.vertices, mesh.triangles)
        x = np.asarray(vertices, np.float64)
        estimate = np.asarray(anchor, np.float64) if anchor is not None and len(anchor) == len(fi) else None
        seen = np.asarray(visibility)[fi] if visibility is not None and len(visibility) == mesh.n_vertices \
            else None
        self._mean, offsets = fuse(self._mean, x.take(fi, axis=0), estimate, self._shape,
                                   trust(len(fi), anchor_confidence, seen, p.covered_below), p.rate)
        move = self._solver.displacement(offsets)
        move = limit_step(x, move, mesh.triangles, self._areas)
        return {"fused": (x + move).astype(np.float32)}
