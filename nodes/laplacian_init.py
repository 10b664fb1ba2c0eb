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

import igl
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from nodeflow.node import Node
from nodeflow.ports import Input, Output
from nodes.types import MESH, POINTS, VERTICES, Mesh


def laplace_beltrami(vertices: np.ndarray, triangles: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Cotangent Laplacian ``L`` (½(cot α + cot β) off the diagonal) and Voronoi mass ``M``.

    ``Δ = M⁻¹ L`` is eq. 8 up to its constant factor. Both are (V, V) sparse.
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    lap = igl.cotmatrix(v, f).tocsr()
    mass = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_VORONOI).tocsr()
    return lap, mass


class HarmonicSolver:
    """Solves eq. 9 for one mesh: factorised once, then one solve per frame.

    Parameters
    ----------
    mesh : Mesh
        Its reference vertices define the operator.
    """

    def __init__(self, mesh: Mesh):
        self.mesh = mesh
        n = mesh.n_vertices
        lap, _ = laplace_beltrami(mesh.vertices, mesh.triangles)
        fixed = np.zeros(n, bool)
        fixed[mesh.feature_index] = True
        fixed[mesh.seam_index] = True
        self.free = np.flatnonzero(~fixed)
        self.fixed = np.flatnonzero(fixed)
        self._l_ph = lap[self.free][:, self.fixed]
        self._lu = splu((-lap[self.free][:, self.free]).tocsc()) if len(self.free) else None

    def displacement(self, feature_displacement: np.ndarray) -> np.ndarray:
        """(H, 2) feature displacements → (V, 2) harmonic displacement of every vertex."""
        mesh = self.mesh
        d = np.zeros((mesh.n_vertices, 2))
        d[mesh.feature_index] = feature_displacement
        d[mesh.seam_index] = mesh.boundary_positions(feature_displacement)
        if self._lu is not None:
            d[self.free] = self._lu.solve(self._l_ph @ d[self.fixed])
        return d


class LaplacianInit(Node):
    """Initial guess of every vertex from the tracked feature points (harmonic deformation).

    First frame / new mesh: the mesh's own vertices are the base. Otherwise the
    base is the previous frame's refined mesh (``base``, a back edge); the
    feature vertices move to ``points`` and the rest follow harmonically.
    """

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    points = Input(POINTS, description="tracked feature points this frame, px")
    base = Input(VERTICES, optional=True, description="previous frame's vertices (back edge)")
    vertices = Output(VERTICES, description="initial guess of every vertex, px")

    def open(self) -> None:
        self._solver: HarmonicSolver | None = None

    def reset(self) -> None:
        self._solver = None

    def process(self, timestamp: int, mesh: Mesh, points: np.ndarray,
                base: np.ndarray | None = None) -> dict[str, Any]:
        if self._solver is None or self._solver.mesh is not mesh:
            self._solver = HarmonicSolver(mesh)
        if base is None or len(base) != mesh.n_vertices:
            base = mesh.vertices
        base = np.asarray(base, np.float64)
        d = self._solver.displacement(np.asarray(points, np.float64) - base[mesh.feature_index])
        return {"vertices": (base + d).astype(np.float32)}
