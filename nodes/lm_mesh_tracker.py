"""LMMeshTracker: Levenberg–Marquardt mesh tracking (SPEC §2.3, eqs. 1–5).

Find the vertex positions ``x`` in frame ``t`` minimising
``E = E_data + λ E_smooth``. Each triangle maps affinely onto its displaced
version (eq. 1), so a reference pixel ``p`` lands at ``Σ_k β_k(p) x_k``.

Data term (``data_term``):

``triangle_sum`` (the paper, eqs. 2–3)
    per triangle ``(Σ_p I_r(p) − Σ_p I_t(f_T(p)))²``; residuals are divided
    by the mean pixel count per triangle (a constant) so λ is comparable.
``per_pixel`` (Sibbing et al. 2011)
    per pixel ``(I_r(p) − I_t(f_T(p)))²``.
``normalised``
    per pixel, after subtracting each triangle's mean on both sides.

``photometric: true`` fits a global gain and bias between the reference and
the frame at every iteration (two cameras, exposure drift). The reference
(``reference``) is the previous frame (the paper), the frame on which the
mesh was built (no drift), or both. The Jacobian of a pixel's value with
respect to vertex ``k`` is ``∇I_t(f(p)) β_k(p)``; normal equations are
accumulated per triangle (6x6 blocks) into a sparse matrix and solved with
damping ``μ diag(H)``.

Smoothness (``smoothness``): ``eq4`` and ``vector`` act on the
frame-to-frame displacement ``d = x − x_prev`` with chordal weights
(``ω_ij = ‖p_i − p_j‖``, ``ω_i = Σ_j ω_ij``): ``eq4`` is the paper's
``((1/ω_i) Σ_j ω_ij ‖d_i − d_j‖)²`` with the norm smoothed by ``eps``,
``vector`` the umbrella form ``‖(1/ω_i) Σ_j ω_ij (d_i − d_j)‖²``. Both let
small non-smooth increments accumulate over a clip (swirls in textureless
cheeks on real video). ``harmonic`` (default) penalises the cotangent
Laplacian of the deformation from the mesh's reference at interior vertices
— zero on any affine motion, so head rotation costs nothing — and keeps the
boundary vertices smooth from frame to frame; measured best on synthetic
ground truth and visibly regular on real clips. ``lam`` is relative: the
smoothness Hessian is scaled so that ``lam = 1`` weighs it like the data
term's mean curvature.

State: on a new mesh, the frame it arrives with becomes the reference (its
pixel table is built once); ``reset()`` forgets it. Initial guess
(``initial_guess``): the Laplacian guess input (or the previous positions
when they fit better: a jumped feature point must not mislead LM), the
previous velocity, or the previous positions ("zero" motion).

YAML::

    lm:
      type: LMMeshTracker
      inputs: {frame: src.frame, mesh: mesh.mesh@latest, guess: init.vertices,
               prev_frame: src.frame@prev, prev_vertices: lm.vertices@prev}
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np
import scipy.sparse as sp
from pydantic import BaseModel, ConfigDict, Field
from scipy.linalg import solveh_banded
from scipy.sparse.csgraph import reverse_cuthill_mckee

from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.laplacian_init import laplace_beltrami
from nodes.mesh_raster import PixelTable, pixel_table, sample_bilinear
from nodes.types import FRAME, MESH, VERTICES, Frame, Mesh


class LMParams(BaseModel):
    """Variants and settings of the mesh tracker (each one an ablation axis)."""

    model_config = ConfigDict(extra="forbid")
    data_term: Literal["triangle_sum", "per_pixel", "normalised"] = Field(
        "per_pixel", description="photometric residual: per triangle sum, per pixel, or zero-mean")
    reference: Literal["previous", "first", "both"] = Field(
        "first", description="compare with the previous frame, the mesh's first frame, or both")
    smoothness: Literal["eq4", "vector", "harmonic"] = Field(
        "harmonic", description="eq. 4 as written or umbrella (both on the frame-to-frame motion), or "
        "the cotangent Laplacian of the deformation from the mesh's reference")
    lam: float = Field(3.0, ge=0, description="smoothness weight, relative to the data curvature")
    iterations: int = Field(2, ge=1, le=100, description="most LM iterations per frame")
    initial_guess: Literal["laplacian", "previous_velocity", "zero"] = Field(
        "laplacian", description="start from the Laplacian guess, constant velocity, or no motion")
    photometric: bool = Field(True, description="fit a global gain and bias per frame")
    eps: float = Field(0.05, gt=0, description="smoothing of the norm in eq. 4, px")
    pixel_step: int = Field(2, ge=1, le=8, description="use every n-th reference pixel in x and y")
    tolerance: float = Field(0.05, gt=0, description="stop when no vertex moves more than this, px")
    min_gradient: float = Field(0.0, ge=0, description="use only reference pixels with a gradient of "
                                "at least this, gray levels/px (flat pixels add cost, little information)")
    robust: float = Field(0.0, ge=0, description="Huber threshold in robust std of the residual "
                          "(pixels that do not match — teeth, silhouette — weigh less); 0: least squares")


_PAIRS = [(k, m) for k in range(3) for m in range(k, 3)]
_PAIR_INDEX = np.array([[_PAIRS.index((min(k, m), max(k, m))) for m in range(3)] for k in range(3)])


def frame_stack(frame: Frame) -> np.ndarray:
    """(H, W, 3) float32 [I, ∂I/∂x, ∂I/∂y] of a frame, computed once and shared."""
    def build() -> np.ndarray:
        gx, gy = frame.gradients
        return cv2.merge([frame.gray, gx, gy])
    return frame.shared("intensity_gradient_stack", build)


@dataclass
class Reference:
    """A reference image with the pixel table of the mesh on it.

    The per-triangle sums the normal equations need are sparse products
    prepared here once: ``sum_matrix`` (F, N) sums pixels per triangle,
    ``bary_matrix`` (3F, N) weights them by β_k, ``pair_matrix`` (6F, N) by
    β_k β_m (k ≤ m); ``triangle_scale`` is 1 / the mean pixel count of the
    covered triangles (the triangle-sum residuals' scale).
    """

    table: PixelTable
    intensity: np.ndarray
    sum_matrix: sp.csr_matrix
    bary_matrix: sp.csr_matrix
    pair_matrix: sp.csr_matrix
    triangle_scale: float


def make_reference(frame: Frame, vertices: np.ndarray, triangles: np.ndarray,
                   step: int = 1, min_gradient: float = 0.0) -> Reference:
    """The reference pixels of a mesh on a frame, keeping those with |∇I| ≥ ``min_gradient``."""
    table = pixel_table(vertices, triangles, frame.shape, step)
    ij = table.xy.astype(np.intp)
    if min_gradient > 0:
        gx, gy = frame.gradients
        keep = np.hypot(gx[ij[:, 1], ij[:, 0]], gy[ij[:, 1], ij[:, 0]]) >= min_gradient
        table = table.subset(keep)
        ij = ij[keep]
    b, tri = table.bary, table.triangle
    n, f = len(tri), len(triangles)
    cols = np.arange(n)
    ones = sp.csr_matrix((np.ones(n), (tri, cols)), shape=(f, n))
    bary = sp.csr_matrix((b.T.ravel(), ((np.arange(3)[:, None] * f + tri).ravel(), np.tile(cols, 3))),
                         shape=(3 * f, n))
    pairs = np.stack([b[:, k] * b[:, m] for k, m in _PAIRS])
    pair = sp.csr_matrix((pairs.ravel(), ((np.arange(6)[:, None] * f + tri).ravel(), np.tile(cols, 6))),
                         shape=(6 * f, n))
    covered = table.counts[table.counts > 0]
    scale = 1.0 / max(float(covered.mean()), 1.0) if covered.size else 1.0
    return Reference(table, frame.gray[ij[:, 1], ij[:, 0]].astype(np.float64), ones, bary, pair, scale)


class MeshModel:
    """What the tracker precomputes per mesh: dof indices, smoothness operator."""

    def __init__(self, mesh: Mesh):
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
        self.umbrella_bands = self.to_bands(self.umbrella_h)
        self.harmonic, self.boundary_umbrella = self._harmonic_operators(v, t)
        self.harmonic_h = (self.harmonic.T @ self.harmonic
                           + self.boundary_umbrella.T @ self.boundary_umbrella).tocsr()
        self.harmonic_bands = self.to_bands(self.harmonic_h)
        self.harmonic_trace = float(self.harmonic_h.diagonal().mean())

    def _harmonic_operators(self, v: np.ndarray, t: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Interior rows of the cotangent Laplacian (unit diagonal) and boundary rows of the umbrella.

        The first, applied to the deformation from the reference, is zero on
        any affine motion (linear precision: head rotation and scale cost
        nothing) and penalises the non-harmonic distortion — swirls — that
        frame-to-frame smoothness lets accumulate; the second keeps the
        boundary vertices, where the Laplacian has no such property, smooth
        from frame to frame. Both ⊗ I₂.
        """
        lap, _ = laplace_beltrami(v, t)
        edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        uniq, counts = np.unique(edges, axis=0, return_counts=True)
        boundary = np.unique(uniq[counts == 1])
        interior = np.setdiff1d(np.arange(len(v)), boundary)
        rows = lap[interior]
        rows = sp.diags(1.0 / np.abs(rows[np.arange(len(interior)), interior].A1)) @ rows
        pick = sp.identity(len(v), format="csr")[boundary]
        umbrella = pick @ (sp.identity(len(v), format="csr")
                           - sp.csr_matrix((self.edge_w, (self.edge_i, self.edge_j)), shape=(len(v), len(v))))
        return (sp.kron(rows, sp.identity(2), format="csr"),
                sp.kron(umbrella, sp.identity(2), format="csr"))

    def _band_slots(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which (row, col) entries lie in the upper band, and their flat index in the band array."""
        i, j = self.rank[rows], self.rank[cols]
        upper = i <= j
        return upper, (self.bandwidth + i[upper] - j[upper]) * self.n + j[upper]

    def blocks_to_bands(self, blocks: np.ndarray) -> np.ndarray:
        """(F, 6, 6) triangle blocks → (bandwidth + 1, n) upper band storage in RCM order."""
        flat = np.bincount(self._block_slots, weights=blocks.ravel()[self._block_upper],
                           minlength=(self.bandwidth + 1) * self.n)
        return flat.reshape(self.bandwidth + 1, self.n)

    def to_bands(self, h: sp.spmatrix) -> np.ndarray:
        """A sparse symmetric matrix with this mesh's pattern → upper band storage."""
        coo = h.tocoo()
        upper, slots = self._band_slots(coo.row, coo.col)
        flat = np.bincount(slots, weights=coo.data[upper], minlength=(self.bandwidth + 1) * self.n)
        return flat.reshape(self.bandwidth + 1, self.n)

    def solve(self, bands: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve the SPD system in band storage for ``rhs`` in natural order (banded Cholesky)."""
        x = solveh_banded(bands, rhs[self.order], check_finite=False)
        out = np.empty_like(x)
        out[self.order] = x
        return out

    def smoothness(self, x: np.ndarray, x_prev: np.ndarray, form: str,
                   eps: float) -> tuple[float, np.ndarray, np.ndarray]:
        """Cost, gradient (n,) and Gauss–Newton Hessian (band storage) of E_smooth at (V, 2) positions.

        ``harmonic`` measures the interior deformation from the mesh's reference
        and the boundary motion from ``x_prev``; the other forms the motion from
        ``x_prev``.
        """
        if form == "harmonic":
            r1 = self.harmonic @ (x - self.mesh.vertices).ravel()
            r2 = self.boundary_umbrella @ (x - x_prev).ravel()
            grad = self.harmonic.T @ r1 + self.boundary_umbrella.T @ r2
            return float(r1 @ r1 + r2 @ r2), grad, self.harmonic_bands
        d = x - x_prev
        flat = d.ravel()
        if form == "vector":
            r = self.umbrella @ flat
            return float(r @ r), self.umbrella.T @ r, self.umbrella_bands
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


def _blocks_from_moments(moments: np.ndarray) -> np.ndarray:
    """(F, 6, 3) sums of β_k β_m · (gx², gx gy, gy²) → (F, 6, 6) Hessian blocks (dof = 2k + axis)."""
    f = len(moments)
    m = moments[:, _PAIR_INDEX]
    out = np.empty((f, 3, 2, 3, 2))
    out[:, :, 0, :, 0] = m[..., 0]
    out[:, :, 0, :, 1] = m[..., 1]
    out[:, :, 1, :, 0] = m[..., 1]
    out[:, :, 1, :, 1] = m[..., 2]
    return out.reshape(f, 6, 6)


def _per_vertex(stacked: np.ndarray, f: int) -> np.ndarray:
    """(3F, 2) sums Σ β_k · v_a → (F, 6) in dof order 2k + a."""
    return stacked.reshape(3, f, 2).transpose(1, 0, 2).reshape(f, 6)


def _photometric_residual(ref: Reference, s: np.ndarray, photometric: bool) -> tuple[np.ndarray, float]:
    """Residual I_r − (gain·I + bias) per pixel, with the least-squares gain and bias, and the gain."""
    value = s[:, 0]
    gain, bias = 1.0, 0.0
    if photometric and len(value) > 2:
        vm, im = value.mean(), ref.intensity.mean()
        var = float(((value - vm) ** 2).mean())
        gain = float(((value - vm) * (ref.intensity - im)).mean()) / var if var > 1e-9 else 1.0
        bias = im - gain * vm
    return ref.intensity - (gain * value + bias), gain


def _residual_cost(ref: Reference, r: np.ndarray, kind: str) -> float:
    """E_data of one reference from its per-pixel residuals (N,), for each data term."""
    if kind == "triangle_sum":
        rt = (ref.sum_matrix @ r) * ref.triangle_scale
        return float(rt @ rt)
    if kind == "normalised":
        return float(r @ r - ((ref.sum_matrix @ r) ** 2 / np.maximum(ref.table.counts, 1)).sum())
    return float(r @ r)


def data_cost(refs: list[Reference], frame: Frame, x: np.ndarray, kind: str, photometric: bool) -> float:
    """E_data alone at (V, 2) positions (no derivatives): to pick the best starting point cheaply."""
    stack = frame_stack(frame)
    cost = 0.0
    for ref in refs:
        s = sample_bilinear(stack, ref.table.warp(x))[:, :1].astype(np.float64)
        cost += _residual_cost(ref, _photometric_residual(ref, s, photometric)[0], kind)
    return cost


def data_terms(model: MeshModel, refs: list[Reference], frame: Frame, x: np.ndarray,
               kind: str, photometric: bool, robust: float = 0.0) -> tuple[float, np.ndarray, np.ndarray]:
    """Cost, gradient (n,) and per-triangle Hessian blocks (F, 6, 6) of E_data at (V, 2) positions."""
    stack = frame_stack(frame)
    f = len(model.mesh.triangles)
    cost, grad, blocks = 0.0, np.zeros(model.n), np.zeros((f, 6, 6))
    for ref in refs:
        s = sample_bilinear(stack, ref.table.warp(x)).astype(np.float64)
        r, gain = _photometric_residual(ref, s, photometric)
        g = gain * s[:, 1:]
        if kind == "triangle_sum":
            ut = _per_vertex(ref.bary_matrix @ g, f) * ref.triangle_scale
            rt = (ref.sum_matrix @ r) * ref.triangle_scale
            blocks += ut[:, :, None] * ut[:, None, :]
            gt = -ut * rt[:, None]
        else:
            if robust > 0:
                scale = 1.4826 * float(np.median(np.abs(r - np.median(r)))) + 1e-6
                w = np.sqrt(np.minimum(1.0, robust * scale / np.maximum(np.abs(r), 1e-12)))
                g, r = g * w[:, None], r * w
            gg = np.c_[g[:, 0] * g[:, 0], g[:, 0] * g[:, 1], g[:, 1] * g[:, 1]]
            blocks += _blocks_from_moments((ref.pair_matrix @ gg).reshape(6, f, 3).transpose(1, 0, 2))
            gt = -_per_vertex(ref.bary_matrix @ (g * r[:, None]), f)
            if kind == "normalised":
                u_sum = _per_vertex(ref.bary_matrix @ g, f)
                n_t = np.maximum(ref.table.counts, 1).astype(np.float64)
                blocks -= u_sum[:, :, None] * u_sum[:, None, :] / n_t[:, None, None]
                gt += u_sum * ((ref.sum_matrix @ r) / n_t)[:, None]
        cost += _residual_cost(ref, r, kind)
        grad += np.bincount(model.dof.ravel(), weights=gt.ravel(), minlength=model.n)
    return cost, grad, blocks


def track_frame(model: MeshModel, refs: list[Reference], frame: Frame, starts: list[np.ndarray],
                x_prev: np.ndarray, params: LMParams) -> tuple[np.ndarray, float]:
    """Refine (V, 2) positions by Levenberg–Marquardt from the best of ``starts``.

    Returns (positions, final cost). Starting from the candidate of lowest
    photometric cost (a residual evaluation each, no derivatives) keeps a bad
    initial guess — a feature point that jumped — from leading LM into a
    wrong local minimum.
    """
    x_prev = np.asarray(x_prev, np.float64)
    u = model.bandwidth

    def evaluate(pos: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        cost, grad, blocks = data_terms(model, refs, frame, pos, params.data_term, params.photometric,
                                        params.robust)
        bands = model.blocks_to_bands(blocks)
        if params.lam > 0:
            trace = model.harmonic_trace if params.smoothness == "harmonic" else model.smooth_trace
            scale = params.lam * max(float(bands[u].mean()), 1e-12) / trace
            sc, sg, smooth = model.smoothness(pos, x_prev, params.smoothness, params.eps)
            cost, grad, bands = cost + scale * sc, grad + scale * sg, bands + scale * smooth
        return cost, grad, bands

    candidates = [np.asarray(s, np.float64) for s in starts]
    if len(candidates) > 1:
        x = min(candidates, key=lambda c: data_cost(refs, frame, c, params.data_term, params.photometric))
    else:
        x = candidates[0]
    x = x.copy()
    cost, grad, bands = evaluate(x)
    mu = 1e-3
    for _ in range(params.iterations):
        diag = bands[u]
        floor = 1e-9 * max(float(diag.max()), 1.0)
        damped = bands.copy()
        damped[u] = diag + mu * np.maximum(diag, floor) + floor
        step = model.solve(damped, -grad).reshape(-1, 2)
        candidate = x + step
        new_cost, new_grad, new_bands = evaluate(candidate)
        if new_cost < cost:
            x, cost, grad, bands = candidate, new_cost, new_grad, new_bands
            mu = max(mu * 0.3, 1e-7)
            if np.abs(step).max() < params.tolerance:
                break
        else:
            mu *= 6.0
    return x, cost


class LMMeshTracker(Node):
    """Photometric mesh tracking by Levenberg–Marquardt from the Laplacian guess (eqs. 1–5)."""

    Params = LMParams

    frame = Input(FRAME, description="this frame")
    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    guess = Input(VERTICES, optional=True, description="initial guess (LaplacianInit)")
    prev_frame = Input(FRAME, optional=True, description="previous frame (back edge)")
    prev_vertices = Input(VERTICES, optional=True, description="previous result (back edge)")
    vertices = Output(VERTICES, description="tracked vertices, px")
    residual = Output(Value(float), description="final cost per reference pixel, gray levels²")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._model: MeshModel | None = None
        self._first: Reference | None = None
        self._before_prev: np.ndarray | None = None

    def process(self, timestamp: int, frame: Frame, mesh: Mesh, guess: np.ndarray | None = None,
                prev_frame: Frame | None = None,
                prev_vertices: np.ndarray | None = None) -> dict[str, Any]:
        p = self.params
        if self._model is None or self._model.mesh is not mesh or prev_vertices is None \
                or len(prev_vertices) != mesh.n_vertices:
            self._model = MeshModel(mesh)
            self._first = make_reference(frame, mesh.vertices, mesh.triangles, p.pixel_step, p.min_gradient)
            self._before_prev = None
            return {"vertices": mesh.vertices.copy(), "residual": 0.0}
        x_prev = np.asarray(prev_vertices, np.float64)
        if p.initial_guess == "laplacian" and guess is not None:
            starts = [np.asarray(guess, np.float64), x_prev]
        elif p.initial_guess == "previous_velocity" and self._before_prev is not None:
            starts = [2 * x_prev - self._before_prev]
        else:
            starts = [x_prev]
        refs = []
        if p.reference in ("first", "both"):
            refs.append(self._first)
        if p.reference in ("previous", "both") and prev_frame is not None:
            refs.append(make_reference(prev_frame, x_prev, mesh.triangles, p.pixel_step, p.min_gradient))
        x, cost = track_frame(self._model, refs, frame, starts, x_prev, p)
        self._before_prev = x_prev
        pixels = sum(len(r.intensity) for r in refs)
        return {"vertices": x.astype(np.float32), "residual": cost / max(pixels, 1)}
