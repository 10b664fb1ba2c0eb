"""Shell-style linear deformation of a 3D mesh by a few driving points (SPEC §5, Bickel et al. 2007).

The displacement field d (N, 3) minimises stretching and bending,

    E(d) = k_s ∫ ‖∇d‖² + k_b ∫ (Δd)²  =  tr(dᵀ Q d),   Q = −k_s L + k_b L M⁻¹ L,

(L the cotangent Laplacian, M the Voronoi mass matrix, libigl) subject to the
driving points — surface points, ``C d = u`` — moving by their displacements
u; its Euler–Lagrange equation is −k_s Δd + k_b Δ²d = 0. The KKT system is
factorised once, and since d is linear in u the whole solution is kept as a
response matrix R (N, c): per frame d = R u, one small dense product.

Driving points that depend on others (two at the same surface point, four in
one triangle) cannot all be enforced: a pivoted QR of Cᵀ picks a largest
independent set, and the rest follow the deformation like any vertex.
"""

from __future__ import annotations

import igl
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from nodeflow_capture.errors import InputError
from nodeflow_capture.retarget.surface import SurfacePoints
from scipy.linalg import qr


def shell_energy_matrix(vertices: np.ndarray, triangles: np.ndarray, stretch: float,
                        bend: float) -> sp.csc_matrix:
    """(N, N) Q with E(d) = tr(dᵀ Q d), symmetric positive semi-definite."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(triangles, np.int64)
    laplacian = igl.cotmatrix(v, f)
    mass = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_VORONOI).diagonal()
    floor = 1e-8 * max(float(mass.mean()), 1e-300)
    inverse_mass = sp.diags(1.0 / np.maximum(mass, floor))
    q = -stretch * laplacian + bend * (laplacian @ inverse_mass @ laplacian)
    return sp.csc_matrix(0.5 * (q + q.T))


def independent_rows(matrix: sp.spmatrix, tolerance: float = 1e-9) -> np.ndarray:
    """Indices (sorted) of a largest linearly independent set of the rows of a (c, N) sparse matrix."""
    _, r, pivots = qr(matrix.toarray().T, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > tolerance * max(float(diagonal.max(initial=0.0)), 1e-300)))
    return np.sort(pivots[:rank])


class ShellDeformer:
    """Deforms a mesh (N, 3) so that driving surface points follow given displacements.

    Parameters
    ----------
    vertices : (N, 3) float
    triangles : (F, 3) int
    driving : SurfacePoints
        The c driving points on the rest mesh.
    stretch, bend : float
        k_s and k_b (relative weights; only their ratio matters up to units).
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, driving: SurfacePoints,
                 stretch: float = 1.0, bend: float = 1.0):
        self.vertices = np.asarray(vertices, np.float64)
        self.triangles = np.asarray(triangles, np.int64)
        if stretch < 0 or bend < 0 or stretch + bend <= 0:
            raise InputError(f"Deform3D: stretch ({stretch}) and bend ({bend}) must be ≥ 0, not both 0")
        n = len(self.vertices)
        self.energy = shell_energy_matrix(self.vertices, self.triangles, stretch, bend)
        self.constraints = driving.matrix(self.triangles, n)
        self.enforced = independent_rows(self.constraints)
        enforced = self.constraints[self.enforced]
        c = len(self.enforced)
        kkt = sp.bmat([[self.energy, enforced.T], [enforced, None]], format="csc")
        try:
            lu = spla.splu(kkt)
        except RuntimeError as exc:
            raise InputError("Deform3D: the deformation system is singular for this target (is the mesh "
                            "connected, without degenerate triangles?)") from exc
        self.response = lu.solve(np.vstack([np.zeros((n, c)), np.eye(c)]))[:n]
        if not np.isfinite(self.response).all():
            raise InputError("Deform3D: the deformation system is singular for this target "
                             "and driving points")

    @property
    def dependent(self) -> int:
        """How many driving points depend on others and are not enforced."""
        return self.constraints.shape[0] - len(self.enforced)

    def displacements(self, driving_displacements: np.ndarray) -> np.ndarray:
        """(N, 3) displacement of every vertex for the driving points' (c, 3)."""
        return self.response @ np.asarray(driving_displacements, np.float64)[self.enforced]

    def deform(self, driving_displacements: np.ndarray) -> np.ndarray:
        """(N, 3) deformed vertex positions."""
        return self.vertices + self.displacements(driving_displacements)

    def energy_of(self, displacements: np.ndarray) -> float:
        """E(d) for a displacement field (N, 3)."""
        d = np.asarray(displacements, np.float64)
        return float(np.sum(d * (self.energy @ d)))
