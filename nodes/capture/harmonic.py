"""The harmonic deformation of a mesh (SPEC §2.2, eqs. 6–9).

``Δ = M⁻¹ L`` is the cotangent Laplace–Beltrami operator with Voronoi areas
(eq. 8); :class:`HarmonicSolver` factorises ``L_pp`` once per mesh and solves
eq. 9 for the free vertices given the feature (and seam) displacements.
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
