"""Multiquadric radial basis functions with a per-centre width (SPEC §4, eqs. 10–13).

    f(x) = Σ_j w_j h_j(x) [+ A x + c],   h_j(x) = sqrt(‖x − x_j‖² + s_j²),
    s_j = min_{i≠j} ‖x_i − x_j‖

trained once on the points whose correspondence is known (feature points and
the target's landmarks), in any dimension (2D image plane or 3D). With the
affine term (the usual practice; an ablation switch) the weights are
orthogonal to it and the map reproduces any affine map exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from nodeflow_capture.errors import InputError
from scipy.spatial import cKDTree


def centre_widths(centres: np.ndarray) -> np.ndarray:
    """(n,) s_j: distance from each centre (n, d) to its nearest other centre (eq. 11)."""
    distances, _ = cKDTree(centres).query(centres, k=2)
    return distances[:, 1]


def _kernel(x: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    d2 = np.sum((x[:, None, :] - centres[None, :, :]) ** 2, axis=2)
    return np.sqrt(d2 + widths[None, :] ** 2)


@dataclass(frozen=True)
class MultiquadricRBF:
    """A trained map from R^d to R^k.

    Attributes
    ----------
    centres : (n, d) training points
    widths : (n,) per-centre widths s_j
    weights : (n, k) RBF weights w_j
    affine : (d + 1, k) or None
        Linear part and offset (last row), when trained with the affine term.
    """

    centres: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    affine: np.ndarray | None

    @classmethod
    def fit(cls, centres: np.ndarray, values: np.ndarray, affine: bool = True) -> MultiquadricRBF:
        """Train on ``centres`` (n, d) → ``values`` (n, k); exact at the centres.

        Raises
        ------
        nodeflow_capture.errors.InputError
            For mismatched shapes, non-finite values, repeated centres or too
            few centres for the affine term.
        """
        x = np.asarray(centres, np.float64)
        y = np.asarray(values, np.float64)
        if y.ndim == 1:
            y = y[:, None]
        if x.ndim != 2 or len(x) != len(y):
            raise InputError(f"RBF: {len(x)} centres but {len(y)} values (centres must be (n, d))")
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            raise InputError("RBF: centres or values contain NaN or infinity")
        n, d = x.shape
        if affine and n < d + 1:
            raise InputError(f"RBF with an affine term needs at least {d + 1} centres in {d}D, got {n}")
        widths = centre_widths(x)
        if np.any(widths <= 0):
            raise InputError("RBF: two centres coincide (each centre needs its own position)")
        k = _kernel(x, x, widths)
        if not affine:
            return cls(x, widths, np.linalg.solve(k, y), None)
        p = np.hstack([x, np.ones((n, 1))])
        system = np.block([[k, p], [p.T, np.zeros((d + 1, d + 1))]])
        rhs = np.vstack([y, np.zeros((d + 1, y.shape[1]))])
        solution = np.linalg.solve(system, rhs)
        return cls(x, widths, solution[:n], solution[n:])

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(m, k) values at ``points`` (m, d)."""
        x = np.asarray(points, np.float64)
        out = _kernel(x, self.centres, self.widths) @ self.weights
        if self.affine is not None:
            out += x @ self.affine[:-1] + self.affine[-1]
        return out

    def jacobian(self, points: np.ndarray) -> np.ndarray:
        """(m, k, d) derivatives ∂f_k/∂x_d at ``points`` (m, d): the map's local linear part."""
        x = np.asarray(points, np.float64)
        diff = x[:, None, :] - self.centres[None, :, :]
        h = np.sqrt(np.sum(diff**2, axis=2) + self.widths[None, :] ** 2)
        jac = np.einsum("mjd,jk->mkd", diff / h[:, :, None], self.weights)
        if self.affine is not None:
            jac += self.affine[:-1].T[None]
        return jac


def mean_edge_length(vertices: np.ndarray, triangles: np.ndarray) -> float:
    """Mean length of the unique edges of a triangle mesh (vertices (V, d), triangles (F, 3))."""
    pairs = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges = np.unique(np.sort(pairs, axis=1), axis=0)
    return float(np.mean(np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)))


def displacement_scale(source_vertices: np.ndarray, source_triangles: np.ndarray,
                       target_vertices: np.ndarray, target_triangles: np.ndarray) -> float:
    """s_o^t of eqs. 12–13: the target's mean edge length over the source's."""
    return mean_edge_length(target_vertices, target_triangles) / mean_edge_length(source_vertices,
                                                                                  source_triangles)
