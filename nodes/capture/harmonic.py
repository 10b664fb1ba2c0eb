"""The harmonic deformation of a mesh (SPEC §2.2, eqs. 6–9).

``Δ = M⁻¹ L`` is the cotangent Laplace–Beltrami operator with Voronoi areas
(eq. 8); :class:`HarmonicSolver` solves eq. 9 for the free vertices given the
feature (and seam) displacements. The solution is linear in the feature
displacements, so it is solved once per mesh for each feature point's unit
displacement, and each frame is one (V, H) matrix product.
"""

from __future__ import annotations

import igl
import numpy as np
import scipy.sparse as sp
from nodeflow_capture.types import Mesh
from scipy.sparse.linalg import splu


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
    """Solves eq. 9 for one mesh: once per mesh for every feature point, then one product per frame.

    Parameters
    ----------
    mesh : Mesh
        Its reference vertices define the operator.

    Attributes
    ----------
    free : ndarray, (F,) int
        The vertices eq. 9 solves for (neither feature points nor seam).
    operator : ndarray, (V, H) float64
        Every vertex's displacement per unit displacement of each feature
        point (the feature rows are the identity, the seam rows their
        interpolation along the boundary, the free rows eq. 9's solution).
    """

    def __init__(self, mesh: Mesh):
        self.mesh = mesh
        n, h = mesh.n_vertices, len(mesh.feature_index)
        lap, _ = laplace_beltrami(mesh.vertices, mesh.triangles)
        fixed = np.zeros(n, bool)
        fixed[mesh.feature_index] = True
        fixed[mesh.seam_index] = True
        self.free = free = np.flatnonzero(~fixed)
        operator = np.zeros((n, h))
        operator[mesh.feature_index] = np.eye(h)
        operator[mesh.seam_index] = mesh.boundary_positions(np.eye(h))
        if len(free):
            lu = splu((-lap[free][:, free]).tocsc())
            operator[free] = lu.solve(lap[free] @ operator)
        self.operator = operator

    def displacement(self, feature_displacement: np.ndarray) -> np.ndarray:
        """(H, 2) feature displacements → (V, 2) harmonic displacement of every vertex."""
        return self.operator @ np.asarray(feature_displacement, np.float64)
