"""Per-mesh operators of the mesh tracker: dof layout, smoothness (SPEC eq. 4) and the band solver.

Built once per mesh; the smoothness forms are ``eq4`` (the paper, norms
smoothed by ``eps``), ``vector`` (umbrella) and ``harmonic`` (the cotangent
Laplacian of the deformation from the reference and its affine-precision
counterpart on the boundary, both zero on affine motion).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from nodeflow_capture.capture.harmonic import laplace_beltrami
from nodeflow_capture.geometry import signed_areas
from nodeflow_capture.types import Mesh
from scipy.linalg import solveh_banded
from scipy.sparse.csgraph import reverse_cuthill_mckee

CORNER_PAIRS = [(k, m) for k in range(3) for m in range(k, 3)]
"""The six pairs ``(k, m)``, ``k ≤ m``, of three items — a triangle's corners: the order of the pair
moments (:meth:`MeshModel.moments_to_bands`); the planar shading's basis ``[1, u, v]`` takes its
products in the same order."""
PAIR_INDEX = np.array([[CORNER_PAIRS.index((min(k, m), max(k, m))) for m in range(3)] for k in range(3)])
"""(3, 3): the index in :data:`CORNER_PAIRS` of corners ``k`` and ``m`` (either order)."""
_DOF_A, _DOF_B = np.arange(6)[:, None], np.arange(6)[None, :]  # dof 2k + axis of corner k
_AXES = np.array([[0, 1], [1, 2]])  # (x, x) → gx², (x, y) → gx gy, (y, y) → gy²
MOMENT_OF_BLOCK = PAIR_INDEX[_DOF_A // 2, _DOF_B // 2] * 3 + _AXES[_DOF_A % 2, _DOF_B % 2]
"""(6, 6): which of a triangle's 18 pair moments (pair · 3 + (gx², gx gy, gy²)) each entry of its
Gauss–Newton block is (:meth:`MeshModel.moments_to_bands`)."""


class MeshModel:
    """What the tracker precomputes per mesh: dof indices, smoothness operator.

    The harmonic smoothness may leave a head turn's parallax free once a depth
    per vertex is known (:meth:`set_parallax`; :mod:`nodeflow_capture.capture.parallax`).
    """

    def __init__(self, mesh: Mesh, boundary_shape: float = 1.0):
        self.mesh = mesh
        v = mesh.vertices.astype(np.float64)
        t = mesh.triangles.astype(np.int64)
        self.n = 2 * mesh.n_vertices
        dof = np.stack([2 * t, 2 * t + 1], axis=-1).reshape(len(t), 6)
        self.dof = dof
        self.block_rows = np.broadcast_to(dof[:, :, None], (len(t), 6, 6)).ravel()
        self.block_cols = np.broadcast_to(dof[:, None, :], (len(t), 6, 6)).ravel()
        e = mesh.edges
        length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        i = np.concatenate([e[:, 0], e[:, 1]])
        j = np.concatenate([e[:, 1], e[:, 0]])
        w = np.concatenate([length, length])
        omega = np.bincount(i, weights=w, minlength=mesh.n_vertices)
        self.edge_i, self.edge_j, self.edge_w = i, j, w / omega[i]
        nv = mesh.n_vertices
        umbrella = sp.identity(nv, format="csr") - sp.csr_matrix((self.edge_w, (i, j)), shape=(nv, nv))
        self.umbrella = sp.kron(umbrella, sp.identity(2), format="csr")
        self.umbrella_h = (self.umbrella.T @ self.umbrella).tocsr()
        self.smooth_trace = float(self.umbrella_h.diagonal().mean())
        ring = abs(umbrella)
        pattern = sp.kron((ring.T @ ring).tocsr(), np.ones((2, 2)), format="csr")
        self.order = reverse_cuthill_mckee(pattern.tocsr(), symmetric_mode=True)
        self.rank = np.empty_like(self.order)
        self.rank[self.order] = np.arange(self.n)
        permuted = pattern[self.order][:, self.order].tocoo()
        self.bandwidth = int(np.abs(permuted.row - permuted.col).max())

        self._block_upper, self._block_slots = self._band_slots(self.block_rows, self.block_cols)
        pair, moment = np.divmod(MOMENT_OF_BLOCK, 3)
        # (F, 6, 6): each block entry's index in the pair-major (6, F, 3) moments, the per-pixel term's layout
        moments = pair * (3 * len(t)) + np.arange(len(t))[:, None, None] * 3 + moment
        self._moment_pick = moments.ravel()[self._block_upper]
        self.umbrella_bands = self.to_bands(self.umbrella_h)
        self.harmonic, self.boundary_umbrella = self._harmonic_operators(v, t, boundary_shape)
        self.interior_h = (self.harmonic.T @ self.harmonic).tocsr()
        self.harmonic_t = self.harmonic.T.tocsr()
        self._row_pairs = self._row_pair_slots(self.harmonic)
        self.boundary_h = (self.boundary_umbrella.T @ self.boundary_umbrella).tocsr()
        self.harmonic_h = (self.interior_h + self.boundary_h).tocsr()
        self.harmonic_bands = self.to_bands(self.harmonic_h)
        self.harmonic_trace = float(self.harmonic_h.diagonal().mean())
        self.reference_areas = signed_areas(v, t)
        self.set_parallax(None)

    def _harmonic_operators(self, v: np.ndarray, t: np.ndarray,
                            boundary_shape: float) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Rows on the deformation from the reference, and boundary rows of the umbrella on the motion.

        The first are the interior rows of the cotangent Laplacian (unit
        diagonal) and, scaled by ``boundary_shape``, one row per boundary
        vertex of :func:`boundary_affine_rows`: applied to the deformation,
        both are zero on any affine motion (linear precision: head rotation
        and scale cost nothing) and penalise the non-affine distortion —
        swirls, a dragged jaw — that frame-to-frame smoothness lets accumulate
        and never undoes. The second keeps the boundary vertices smooth from
        frame to frame. Both ⊗ I₂; ``harmonic_row_vertex`` (R,) names the vertex
        of each row of the first (before ⊗ I₂).
        """
        lap, _ = laplace_beltrami(v, t)
        boundary = boundary_vertices(t)
        interior = np.setdiff1d(np.arange(len(v)), boundary)
        rows = lap[interior]
        rows = sp.diags(1.0 / np.abs(rows[np.arange(len(interior)), interior].A1)) @ rows
        self.harmonic_row_vertex = interior
        if boundary_shape > 0:
            affine, kept = boundary_affine_rows(v, self.mesh.edges, boundary)
            rows = sp.vstack([rows, boundary_shape * affine])
            self.harmonic_row_vertex = np.concatenate([interior, kept])
        pick = sp.identity(len(v), format="csr")[boundary]
        umbrella = pick @ (sp.identity(len(v), format="csr")
                           - sp.csr_matrix((self.edge_w, (self.edge_i, self.edge_j)), shape=(len(v), len(v))))
        return (sp.kron(rows, sp.identity(2), format="csr"),
                sp.kron(umbrella, sp.identity(2), format="csr"))

    def set_parallax(self, depth: np.ndarray | None, share: float = 1.0) -> None:
        """Leave ``share`` (0..1) of the parallax of a depth per vertex (V,) — any unit, only its shape
        counts — free in the harmonic smoothness; None: none (:meth:`_parallax`)."""
        self._depth, self._share = depth, share
        self.parallax_basis, self.parallax_inverse, self.harmonic_downdate = self._parallax(depth, share)

    def _row_pair_slots(self, rows: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per row ``a`` of ``rows`` (R, n), the upper-band entries of ``a aᵀ``: (R + 1,) pointers,
        their flat band slots and values (what a row's extra weight adds to the Hessian's bands).

        Built for the rows of each length at once (a mesh has a handful of lengths).
        """
        counts = np.diff(rows.indptr)
        slot_of, value_of = [None] * rows.shape[0], [None] * rows.shape[0]
        for c in np.unique(counts):
            same = np.flatnonzero(counts == c)
            at = rows.indptr[same][:, None] + np.arange(c)
            cols, vals = rows.indices[at], rows.data[at]  # (m, c)
            i = np.repeat(cols, c, axis=1).ravel()
            j = np.tile(cols, (1, c)).ravel()
            products = (vals[:, :, None] * vals[:, None, :]).reshape(len(same), -1)
            upper = (self.rank[i] <= self.rank[j]).reshape(len(same), -1)
            _, slot = self._band_slots(i, j)
            start = np.r_[0, np.cumsum(upper.sum(axis=1))]
            for k, r in enumerate(same):
                slot_of[r] = slot[start[k]:start[k + 1]]
                value_of[r] = products[k][upper[k]]
        pointers = np.r_[0, np.cumsum([len(x) for x in slot_of])]
        return pointers, np.concatenate(slot_of), np.concatenate(value_of)

    def _parallax(self, depth: np.ndarray | None, share: float, extra: np.ndarray | None = None
                  ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """The harmonic smoothness's parallax terms: ``U`` (n, 2), ``share · M⁻¹`` (2, 2) and ``D`` (n, 2).

        A head turn moves vertex ``i`` by an affine map plus ``z_i w`` (its
        depth times the turn's 2-vector, weak perspective).
        The interior rows ``A`` see the affine part as zero; the parallax
        columns ``Z`` (n, 2) they see as ``A Z``. The smoothness of a deformation
        ``d`` becomes ``|A d|² − share · cᵀ M⁻¹ c`` with ``c = Uᵀ d``, ``U = AᵀA Z``,
        ``M = Zᵀ AᵀA Z``: at ``share`` 1 the cost of ``d`` less its best
        parallax ``Z w``, so a turn's nose costs nothing; its Hessian is the
        bands less ``D Dᵀ`` (``D Dᵀ = share · U M⁻¹ Uᵀ``, rank 2), which
        :meth:`solve` takes by the Woodbury identity. All None without a depth,
        at ``share`` 0, or for a flat depth (no parallax to leave free).
        """
        if depth is None or share <= 0:
            return None, None, None
        z = np.asarray(depth, np.float64) - float(np.mean(depth))
        columns = np.zeros((self.n, 2))
        columns[0::2, 0], columns[1::2, 1] = z, z
        basis = self.interior_h @ columns
        if extra is not None:
            basis = basis + self.harmonic_t @ (extra[:, None] * (self.harmonic @ columns))
        normal = columns.T @ basis
        eigen, vectors = np.linalg.eigh(normal)
        if not eigen[0] > 1e-9 * max(float(eigen[-1]), 1e-300):
            return None, None, None
        inverse_sqrt = (vectors / np.sqrt(eigen)) @ vectors.T
        return basis, share * (inverse_sqrt @ inverse_sqrt), np.sqrt(share) * (basis @ inverse_sqrt)

    def _band_slots(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which (row, col) entries lie in the upper band, and their flat index in the band array (stored
        in Fortran order, LAPACK's: band row ``bandwidth + i − j`` of column ``j``)."""
        i, j = self.rank[rows], self.rank[cols]
        upper = i <= j
        return upper, j[upper] * (self.bandwidth + 1) + self.bandwidth + i[upper] - j[upper]

    def blocks_to_bands(self, blocks: np.ndarray) -> np.ndarray:
        """(F, 6, 6) triangle blocks → (bandwidth + 1, n) upper band storage in RCM order."""
        return self._summed_bands(self._block_slots, blocks.ravel()[self._block_upper])

    def moments_to_bands(self, moments: np.ndarray) -> np.ndarray:
        """(F, 6, 3) pair moments → (bandwidth + 1, n) upper band storage in RCM order.

        ``moments[t, p, :]`` are the sums ``Σ β_k β_m (gx², gx gy, gy²)`` over
        the pixels of triangle ``t`` for its corner pair ``p`` = (k, m) of
        :data:`CORNER_PAIRS` (β the barycentric weights, g the image
        gradient): the Gauss–Newton Hessian of a per-pixel residual, whose
        block entry (2k + a, 2m + b) is one moment — so the bands are summed
        from the moments without writing out the (F, 6, 6) blocks
        (:meth:`blocks_to_bands` of those blocks, the same numbers). They are read
        in pair-major order, (6, F, 3), the layout of the per-pixel term's product, whose
        (F, 6, 3) view is then not copied.
        """
        pair_major = np.ascontiguousarray(moments.transpose(1, 0, 2))
        return self._summed_bands(self._block_slots, pair_major.reshape(-1).take(self._moment_pick))

    def to_bands(self, h: sp.spmatrix) -> np.ndarray:
        """A sparse symmetric matrix with this mesh's pattern → upper band storage."""
        coo = h.tocoo()
        upper, slots = self._band_slots(coo.row, coo.col)
        return self._summed_bands(slots, coo.data[upper])

    def _summed_bands(self, slots: np.ndarray, values: np.ndarray) -> np.ndarray:
        """(bandwidth + 1, n) band storage, Fortran-ordered (LAPACK's), of ``values`` summed into their flat
        ``slots`` (:meth:`_band_slots`)."""
        flat = np.bincount(slots, weights=values, minlength=(self.bandwidth + 1) * self.n)
        return flat.reshape(self.n, self.bandwidth + 1).T

    def solve(self, bands: np.ndarray, rhs: np.ndarray, downdate: np.ndarray | None = None,
              diagonal: np.ndarray | None = None) -> np.ndarray:
        """Solve the SPD system ``(K − D Dᵀ) x = rhs``, ``K`` in band storage, ``rhs`` (n,) and the
        optional ``downdate`` ``D`` (n, k) in natural order (banded Cholesky; Woodbury for ``D``).
        ``diagonal`` (n,), in band order, replaces ``K``'s main diagonal (LM's damped one): the
        bands given are left as they are, and not copied for it.

        In single precision (twice as fast; an LM step needs a few digits, and
        the step's cost is checked in double precision), in double where the
        single-precision factorisation fails. With ``D`` the one factorisation
        solves for ``rhs`` and ``D``'s columns together, and ``x = y + Y (I − Dᵀ Y)⁻¹ Dᵀ y``
        (``y = K⁻¹ rhs``, ``Y = K⁻¹ D``). Returns float64.
        """
        ordered = rhs[self.order] if downdate is None else \
            np.column_stack([rhs, downdate]).take(self.order, axis=0)
        single = np.asfortranarray(bands, dtype=np.float32)  # LAPACK's layout: factorised in place
        if diagonal is not None:
            single[self.bandwidth] = diagonal
        try:
            x = solveh_banded(single, ordered.astype(np.float32), overwrite_ab=True, check_finite=False)
        except np.linalg.LinAlgError:
            x = solveh_banded(self._with_diagonal(bands, diagonal), ordered, check_finite=False)
        if not np.isfinite(x).all():
            x = solveh_banded(self._with_diagonal(bands, diagonal), ordered, check_finite=False)
        if downdate is not None:
            y, columns, d = x[:, 0].astype(np.float64), x[:, 1:].astype(np.float64), ordered[:, 1:]
            x = y + columns @ np.linalg.solve(np.eye(d.shape[1]) - d.T @ columns, d.T @ y)
        out = np.empty(len(x), np.float64)
        out[self.order] = x
        return out

    def _with_diagonal(self, bands: np.ndarray, diagonal: np.ndarray | None) -> np.ndarray:
        """``bands``, or a copy with its main diagonal replaced by ``diagonal``."""
        if diagonal is None:
            return bands
        out = bands.copy(order="F")
        out[self.bandwidth] = diagonal
        return out

    def stiffened_harmonic(self, vertex_weights: np.ndarray) -> tuple[Callable, float, np.ndarray | None]:
        """The harmonic smoothness with each vertex's interior and boundary-shape rows weighted by
        ``vertex_weights`` (V,), ≥ 1: what :meth:`smoothness` gives for ``harmonic``, the rows
        reweighted (its trace, what ``lam`` is relative to, stays the unweighted one).

        Only the rows weighing more than 1 are added to the Hessian's bands
        (their ``a aᵀ`` entries, precomputed per row); the parallax left free
        (:meth:`set_parallax`) is taken from the weighted rows, so the Hessian
        less its downdate stays positive semi-definite.
        """
        extra = np.repeat(np.asarray(vertex_weights, np.float64)[self.harmonic_row_vertex] - 1.0, 2)
        rows = np.flatnonzero(extra > 0)
        pointers, slots, values = self._row_pairs
        counts = pointers[rows + 1] - pointers[rows]
        pick = np.repeat(pointers[rows] - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
        bands = self.harmonic_bands.copy(order="F")
        flat = bands.T.reshape(-1)  # a view: the Fortran-ordered bands' transpose is C-contiguous
        np.add.at(flat, slots[pick], np.repeat(extra[rows], counts) * values[pick])
        basis, inverse, downdate = self._parallax(self._depth, self._share, extra)

        def smooth(x: np.ndarray, x_prev: np.ndarray, eps: float,
                   free: float = 1.0) -> tuple[float, np.ndarray, np.ndarray]:
            return self._harmonic(extra, bands, basis, inverse, x, x_prev, free)

        return smooth, self.harmonic_trace, downdate

    def smooth_harmonic(self, x: np.ndarray, x_prev: np.ndarray,
                        eps: float, free: float = 1.0) -> tuple[float, np.ndarray, np.ndarray]:
        """E_smooth ``harmonic``: the deformation from the reference (interior and boundary rows) less
        its parallax (with a depth, :meth:`_parallax`), the boundary's motion.

        Returns cost, gradient (n,) and Gauss–Newton Hessian (band storage; with a
        depth less ``free`` times ``harmonic_downdate`` ``D Dᵀ``) at (V, 2) positions;
        ``free`` (0..1) scales the share of the parallax left free on this frame;
        ``eps`` is unused (the signature of every form).
        """
        return self._harmonic(None, self.harmonic_bands, self.parallax_basis, self.parallax_inverse,
                              x, x_prev, free)

    def _harmonic(self, extra: np.ndarray | None, bands: np.ndarray, basis: np.ndarray | None,
                  inverse: np.ndarray | None, x: np.ndarray, x_prev: np.ndarray,
                  free: float) -> tuple[float, np.ndarray, np.ndarray]:
        """:meth:`smooth_harmonic` with the interior rows' extra weights ``extra`` (R,) or None, the
        Hessian's bands, and the parallax basis ``U`` (n, 2) and ``share · M⁻¹`` (2, 2) or None."""
        d1 = (x - self.mesh.vertices).ravel()
        d2 = (x - x_prev).ravel()
        g1, g2 = self.interior_h @ d1, self.boundary_h @ d2  # the operators' normal matrices: no transposes
        if extra is not None:
            g1 = g1 + self.harmonic_t @ (extra * (self.harmonic @ d1))
        cost = float(d1 @ g1 + d2 @ g2)
        if basis is not None:
            c = basis.T @ d1
            w = free * (inverse @ c)
            cost -= float(c @ w)
            g1 = g1 - basis @ w
        return cost, g1 + g2, bands

    def smooth_vector(self, x: np.ndarray, x_prev: np.ndarray,
                      eps: float) -> tuple[float, np.ndarray, np.ndarray]:
        """E_smooth ``vector``: the umbrella form of eq. 4 on the motion from ``x_prev``."""
        d = (x - x_prev).ravel()
        grad = self.umbrella_h @ d
        return float(d @ grad), grad, self.umbrella_bands

    def smooth_eq4(self, x: np.ndarray, x_prev: np.ndarray,
                   eps: float) -> tuple[float, np.ndarray, np.ndarray]:
        """E_smooth ``eq4``: eq. 4 as written (norms smoothed by ``eps`` px) on the motion from x_prev."""
        d = x - x_prev
        diff = d[self.edge_i] - d[self.edge_j]
        norm = np.sqrt((diff**2).sum(1) + eps**2)
        nv = self.mesh.n_vertices
        r = np.bincount(self.edge_i, weights=self.edge_w * norm, minlength=nv)
        unit = diff / norm[:, None] * self.edge_w[:, None]
        rows = np.repeat(self.edge_i, 4)
        cols = np.stack([2 * self.edge_i, 2 * self.edge_i + 1, 2 * self.edge_j, 2 * self.edge_j + 1], 1)
        vals = np.stack([unit[:, 0], unit[:, 1], -unit[:, 0], -unit[:, 1]], 1)
        jac = sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(nv, self.n))
        return float(r @ r), jac.T @ r, self.to_bands(jac.T @ jac)

    def smoothness(self, form: str) -> tuple[Callable[[np.ndarray, np.ndarray, float],
                                                      tuple[float, np.ndarray, np.ndarray]], float,
                                             np.ndarray | None]:
        """The smoothness form ``form`` (a bound method of :data:`SMOOTHNESS`), its mean Hessian
        diagonal (what ``lam`` is relative to) and the (n, k) low-rank ``D`` its Hessian has less than
        its bands (``D Dᵀ``; None when it is all bands)."""
        method, trace = SMOOTHNESS[form]
        downdate = self.harmonic_downdate if form == "harmonic" else None
        return getattr(self, method), getattr(self, trace), downdate


def boundary_vertices(triangles: np.ndarray) -> np.ndarray:
    """(B,) sorted indices of the vertices on a mesh's boundary (on an edge of one triangle only)."""
    t = np.asarray(triangles, np.int64)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    uniq, counts = np.unique(edges, axis=0, return_counts=True)
    return np.unique(uniq[counts == 1])


def boundary_affine_rows(vertices: np.ndarray, edges: np.ndarray,
                         boundary: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """(R, V) rows ``x_i − Σ_j w_ij x_j`` for boundary vertices ``i``, zero on any affine map of the
    mesh, and the (R,) vertex ``i`` of each row.

    ``w_i`` are the smallest weights over the neighbours ``j`` of ``i`` that
    reproduce its reference position and a constant (``Σ_j w_ij = 1``,
    ``Σ_j w_ij p_j = p_i``: the cotangent Laplacian's linear precision, which
    it lacks on the boundary). A vertex whose neighbours cannot reproduce it
    (fewer than three, or all on a line) gets no row.

    Parameters
    ----------
    vertices : ndarray, (V, 2)
        Reference positions, px.
    edges : ndarray, (E, 2) int
        Unique undirected edges.
    boundary : ndarray, (B,) int
        The boundary vertices.
    """
    v = np.asarray(vertices, np.float64)
    both = np.concatenate([edges, edges[:, ::-1]])
    rows, cols, vals, kept = [], [], [], []
    for i in boundary:
        near = both[both[:, 0] == i, 1]
        design = np.vstack([np.ones(len(near)), v[near].T])  # (3, k)
        target = np.r_[1.0, v[i]]
        w, *_ = np.linalg.lstsq(design, target, rcond=None)  # the smallest weights when k ≥ 3
        if len(near) < 3 or np.abs(design @ w - target).max() > 1e-6 * (1.0 + np.abs(v[i]).max()):
            continue
        rows.extend([len(kept)] * (len(near) + 1))
        cols.extend([int(i), *near.tolist()])
        vals.extend([1.0, *(-w).tolist()])
        kept.append(int(i))
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(kept), len(v))), np.array(kept, np.int64)


SMOOTHNESS: dict[str, tuple[str, str]] = {
    "harmonic": ("smooth_harmonic", "harmonic_trace"),
    "vector": ("smooth_vector", "smooth_trace"),
    "eq4": ("smooth_eq4", "smooth_trace"),
}
"""The smoothness forms by name: (MeshModel method, the attribute holding its Hessian's mean
diagonal). A new one is a method, an entry here and a value of ``LMParams.smoothness``."""
