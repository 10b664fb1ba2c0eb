"""LaplacianInit: the harmonic (Laplacian) initial guess of the mesh (SPEC §2.2, eqs. 6–9).

The feature points' displacements drive the whole mesh: the free vertices
``p`` follow from ``Δ d = 0`` with the feature vertices ``h`` as Dirichlet
constraints, ``Δ_pp d_p = −Δ_ph d_h`` (eq. 9), where ``Δ = M⁻¹ L`` is the
cotangent Laplace–Beltrami operator with Voronoi areas (eq. 8). The vertices
Triangle added on the outline between two feature points move with that
segment, so the region's boundary is fully constrained and affine motion is
reproduced exactly. The row scaling ``M⁻¹`` does not change the solution, so
the symmetric ``L_pp`` is factorised — once per mesh — and each frame only the
right-hand side changes (x and y solved together).

YAML::

    init:
      type: LaplacianInit
      inputs: {mesh: mesh.mesh@latest, points: pf.points, base: lm.vertices@prev}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.harmonic import HarmonicSolver
from nodeflow_capture.types import CONFIDENCE, MESH, POINTS, VERTICES, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output


def affine_motion(points: np.ndarray, displacement: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(M, 2) displacement at ``at`` (M, 2) of the least-squares affine motion of (K, 2) ``points``.

    ``displacement`` (K, 2) is the motion of ``points`` (K ≥ 3, not collinear).
    """
    design = np.column_stack([points, np.ones(len(points))])
    coef, *_ = np.linalg.lstsq(design, displacement, rcond=None)
    return at @ coef[:2] + coef[2]


class LaplacianInit(Node):
    """Initial guess of every vertex from the tracked feature points (harmonic deformation).

    First frame / new mesh: the mesh's own vertices are the base. Otherwise the
    base is the previous frame's refined mesh (``base``, a back edge); the
    feature vertices move to ``points`` and the rest follow harmonically.
    With ``visibility`` (the mesh tracker's, a back edge), feature points it
    found covered do not use their tracked position (LK follows whatever
    covers them): they move with the affine motion of the visible ones.
    """

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    points = Input(POINTS, description="tracked feature points this frame, px")
    base = Input(VERTICES, optional=True, description="previous frame's vertices (back edge)")
    visibility = Input(CONFIDENCE, optional=True, description="previous frame's per-vertex visibility "
                       "(back edge): covered feature points follow the visible ones")
    vertices = Output(VERTICES, description="initial guess of every vertex, px")

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        min_visibility: float = Field(0.5, ge=0, le=1, description="feature points less visible than "
                                      "this are not pinned to their tracked position")
        min_pinned: int = Field(8, ge=3, description="always pin at least this many feature points")

    def open(self) -> None:
        self._solver: HarmonicSolver | None = None

    def reset(self) -> None:
        self._solver = None

    def process(self, timestamp: int, mesh: Mesh, points: np.ndarray,
                base: np.ndarray | None = None, visibility: np.ndarray | None = None) -> dict[str, Any]:
        hidden = np.zeros(len(mesh.feature_index), bool)
        if visibility is not None and len(visibility) == mesh.n_vertices:
            hidden = np.asarray(visibility)[mesh.feature_index] < self.params.min_visibility
            if (~hidden).sum() < self.params.min_pinned:
                hidden[:] = False
        if self._solver is None or self._solver.mesh is not mesh:
            self._solver = HarmonicSolver(mesh)
        if base is None or len(base) != mesh.n_vertices:
            base = mesh.vertices
        base = np.asarray(base, np.float64)
        moved = np.asarray(points, np.float64) - base[mesh.feature_index]
        if hidden.any():
            moved[hidden] = affine_motion(base[mesh.feature_index][~hidden], moved[~hidden],
                                          base[mesh.feature_index][hidden])
        d = self._solver.displacement(moved)
        return {"vertices": (base + d).astype(np.float32)}
