"""Reference pixels and the photometric data terms of the mesh tracker (SPEC §2.3, eqs. 1–3).

A :class:`Reference` is an image with the pixel table of the mesh on it;
:func:`data_terms` gives the cost, gradient and per-triangle Gauss–Newton
blocks of E_data at given vertex positions for the three data terms
(``triangle_sum``: the paper's eq. 2; ``per_pixel``: Sibbing et al.;
``normalised``: per pixel after subtracting each triangle's mean), with an
optional gain and bias (``shading``: one pair per frame, or a pair linear in
the position on the face) and a Huber weight.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
from nodeflow_capture.capture.mesh_model import CORNER_PAIRS, MOMENT_OF_BLOCK, PAIR_INDEX, MeshModel
from nodeflow_capture.capture.raster import PixelTable, pixel_table, sample_bilinear
from nodeflow_capture.types import Frame

_NORMAL_PAIR = np.tile(PAIR_INDEX, (2, 2))
_NORMAL_MOMENT = np.kron([[0, 1], [1, 2]], np.ones((3, 3), np.intp))


@dataclass(frozen=True)
class FrameStack:
    """[I, ∂I/∂x, ∂I/∂y] of a frame region, for sampling at warped pixel positions.

    Attributes
    ----------
    data : ndarray, (h, w, 3) float32
        Intensity (gray levels) and its Scharr derivatives (gray levels/px).
    origin : ndarray, (2,) float64
        Image position (x, y) of ``data[0, 0]``, px.
    """

    data: np.ndarray
    origin: np.ndarray

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """(N, 3) bilinear samples at (N, 2) image positions (clamped to the region)."""
        return sample_bilinear(self.data, xy, self.origin)


def frame_stack(frame: Frame, box: tuple[int, int, int, int] | None = None) -> FrameStack:
    """The :class:`FrameStack` of a frame, or of the region ``box`` (x0, y0, x1, y1, px) of it.

    A region is all the mesh tracker samples in a frame (the face and a
    margin), so the derivatives are computed there only; the region gets a
    one-pixel apron so its derivatives equal the whole frame's.
    """
    h, w = frame.shape
    if box is None:
        gx, gy = frame.gradients
        return FrameStack(cv2.merge([frame.gray, gx, gy]), np.zeros(2))
    x0, y0 = max(box[0] - 1, 0), max(box[1] - 1, 0)
    x1, y1 = min(box[2] + 2, w), min(box[3] + 2, h)
    gray = np.ascontiguousarray(frame.gray[y0:y1, x0:x1])
    gx = cv2.Scharr(gray, cv2.CV_32F, 1, 0, scale=1.0 / 32.0)
    gy = cv2.Scharr(gray, cv2.CV_32F, 0, 1, scale=1.0 / 32.0)
    return FrameStack(cv2.merge([gray, gx, gy]), np.array([x0, y0], np.float64))


@dataclass
class Reference:
    """A reference image with the pixel table of the mesh on it.

    The per-triangle sums the normal equations need are sparse products
    prepared here once: ``sum_matrix`` (F, N) sums pixels per triangle,
    ``bary_matrix`` (3F, N) weights them by β_k, ``pair_matrix`` (6F, N) by
    β_k β_m (k ≤ m); ``triangle_scale`` is 1 / the mean pixel count of the
    covered triangles (the triangle-sum residuals' scale); ``bary_square``
    (N,) is Σ_k β_k² per pixel (what a pixel adds to the Hessian's trace). The
    sparse matrices are compressed by column (as :attr:`PixelTable.interpolation`).
    """

    table: PixelTable
    intensity: np.ndarray
    sum_matrix: sp.csc_matrix
    bary_matrix: sp.csc_matrix
    pair_matrix: sp.csc_matrix
    triangle_scale: float
    bary_square: np.ndarray
    shading_basis: np.ndarray
    shading_products: np.ndarray


SHADING_STEP = 4
"""The planar shading's six parameters are fitted on every 4th reference pixel (thousands remain)."""


def make_reference(frame: Frame, vertices: np.ndarray, triangles: np.ndarray,
                   step: int = 1, min_gradient: float = 0.0, max_pixels: int = 0) -> Reference:
    """The reference pixels of a mesh on a frame, keeping those with |∇I| ≥ ``min_gradient``.

    Every ``step``-th pixel in x and y; with ``max_pixels`` > 0 the step grows
    until at most about that many are kept, so the per-frame cost of a large
    face (a close-up, a high-resolution camera) stays that of a smaller one.
    """
    table = pixel_table(vertices, triangles, frame.shape, step)
    if 0 < max_pixels < len(table.xy):
        step = int(np.ceil(step * np.sqrt(len(table.xy) / max_pixels)))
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
    ones = sp.csc_matrix((np.ones(n), (tri, cols)), shape=(f, n))
    bary = sp.csc_matrix((b.T.ravel(), ((np.arange(3)[:, None] * f + tri).ravel(), np.tile(cols, 3))),
                         shape=(3 * f, n))
    pairs = np.stack([b[:, k] * b[:, m] for k, m in CORNER_PAIRS])
    pair = sp.csc_matrix((pairs.ravel(), ((np.arange(6)[:, None] * f + tri).ravel(), np.tile(cols, 6))),
                         shape=(6 * f, n))
    covered = table.counts[table.counts > 0]
    scale = 1.0 / max(float(covered.mean()), 1.0) if covered.size else 1.0
    return Reference(table, frame.gray[ij[:, 1], ij[:, 0]].astype(np.float64), ones, bary, pair, scale,
                     (b.astype(np.float64) ** 2).sum(axis=1), *shading_basis(table.xy))


def shading_basis(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) [1, u, v] of reference pixels (N, 2) — their position, centred and over the RMS
    radius — and the (M, 6) pairwise products ``b_i b_j`` (i ≤ j) of every :data:`SHADING_STEP`-th
    pixel, for the planar shading's fit."""
    xy = np.asarray(xy, np.float64)
    if not len(xy):
        return np.zeros((0, 3)), np.zeros((0, 6))
    d = xy - xy.mean(axis=0)
    radius = max(float(np.sqrt((d**2).sum(axis=1).mean())), 1e-9)
    basis = np.c_[np.ones(len(xy)), d / radius]
    sparse = basis[::SHADING_STEP]
    return basis, np.stack([sparse[:, i] * sparse[:, j] for i, j in CORNER_PAIRS], axis=1)


def _blocks_from_moments(moments: np.ndarray) -> np.ndarray:
    """(F, 6, 3) sums of β_k β_m · (gx², gx gy, gy²) → (F, 6, 6) Hessian blocks (dof = 2k + axis)."""
    return moments.reshape(len(moments), 18)[:, MOMENT_OF_BLOCK]


def _per_vertex(stacked: np.ndarray, f: int) -> np.ndarray:
    """(3F, 2) sums Σ β_k · v_a → (F, 6) in dof order 2k + a."""
    return stacked.reshape(3, f, 2).transpose(1, 0, 2).reshape(f, 6)


def robust_scale(r: np.ndarray) -> float:
    """Robust standard deviation of residuals (N,) from the lower quartile of |r| (``q25 / 0.3186``).

    Estimated on every third residual (ample for the thousands a mesh has);
    an occluder over up to three quarters of the face does not inflate it (the
    median, 1.4826 · median |r|, breaks down at half).
    """
    a = np.abs(r[::3]) if len(r) >= 300 else np.abs(r)
    k = len(a) // 4
    return float(np.partition(a, k)[k]) / 0.3186 + 1e-6 if len(a) else 1.0


def _ridge_solve(normal: np.ndarray, rhs: np.ndarray, previous: np.ndarray | None,
                 inertia: float) -> np.ndarray:
    """Solve ``normal · c = rhs``, with ``previous`` (the last frame's ``c``) as a prior weighing
    ``inertia`` times the data's own information on each coefficient (its normal matrix's diagonal)."""
    if previous is not None and inertia > 0:
        prior = inertia * normal.diagonal()
        normal = normal.copy()
        normal.flat[::len(normal) + 1] += prior
        rhs = rhs + prior * previous
    return np.linalg.solve(normal, rhs)


def _gain_bias(value: np.ndarray, intensity: np.ndarray, weights: np.ndarray,
               previous: np.ndarray | None = None, inertia: float = 0.0) -> np.ndarray:
    """(2,) weighted least-squares [gain, bias] taking ``value`` closest to ``intensity`` (N,),
    drawn towards ``previous`` (:func:`_ridge_solve`). Without weight: [1, 0]; on a flat ``value``:
    gain 1 and the mean difference."""
    total = float(weights.sum())
    if total <= 1e-9:
        return np.array([1.0, 0.0])
    vm, im = float(weights @ value) / total, float(weights @ intensity) / total
    if not float(weights @ (value - vm) ** 2) / total > 1e-9:
        return np.array([1.0, im - vm])
    wv = weights * value
    normal = np.array([[float(wv @ value), total * vm], [total * vm, total]])
    return _ridge_solve(normal, np.array([float(wv @ intensity), total * im]), previous, inertia)


def _planar_gain_bias(value: np.ndarray, intensity: np.ndarray, weights: np.ndarray,
                      products: np.ndarray, basis: np.ndarray, previous: np.ndarray | None = None,
                      inertia: float = 0.0) -> np.ndarray:
    """(6,) coefficients of a gain and a bias that are each a plane over the face (weighted least
    squares), drawn towards ``previous`` (:func:`_ridge_solve`).

    ``basis`` (N, 3) is ``[1, u, v]`` and ``products`` (M, 6) its pairwise
    products on every :data:`SHADING_STEP`-th row (:func:`shading_basis`): the
    six parameters are fitted on those M pixels by 6x6 normal equations from
    two matrix products. The gain per pixel is ``basis @ c[:3]``, the bias
    ``basis @ c[3:]``; without information, gain 1 and bias 0.
    """
    flat = np.array([1.0, 0, 0, 0, 0, 0])
    if float(weights.sum()) <= 1e-9:
        return flat
    w, v, i = (a[::SHADING_STEP] for a in (weights, value, intensity))
    wv = w * v
    moments = np.empty((len(w), 3))
    np.multiply(wv, v, out=moments[:, 0])
    moments[:, 1], moments[:, 2] = wv, w
    sums = products.T @ moments  # (6, 3): Σ w v² bb, Σ w v bb, Σ w bb
    normal = sums[_NORMAL_PAIR, _NORMAL_MOMENT]  # [[Σ w v² bbᵀ, Σ w v bbᵀ], [Σ w v bbᵀ, Σ w bbᵀ]]
    eigen = np.linalg.eigvalsh(normal)  # ascending; the condition number is their ratio
    if not eigen[0] > 1e-12 * eigen[-1]:
        return flat
    targets = np.empty((len(w), 2))
    np.multiply(wv, i, out=targets[:, 0])
    np.multiply(w, i, out=targets[:, 1])
    rhs = (basis[::SHADING_STEP].T @ targets).T.ravel()
    return _ridge_solve(normal, rhs, previous, inertia)


def apply_shading(ref: Reference, value: np.ndarray, coefficients: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray | float]:
    """(N,) ``gain·value + bias`` and the gain (per pixel (N,), or a float for one pair) of
    coefficients from :func:`_gain_bias` (2,) or :func:`_planar_gain_bias` (6,)."""
    if len(coefficients) == 2:
        return coefficients[0] * value + coefficients[1], float(coefficients[0])
    gain = ref.shading_basis @ coefficients[:3]
    return gain * value + ref.shading_basis @ coefficients[3:], gain


def _photometric_residual(ref: Reference, s: np.ndarray, shading: str, prior: np.ndarray | None = None,
                          previous: np.ndarray | None = None, inertia: float = 0.0
                          ) -> tuple[np.ndarray, np.ndarray | float, np.ndarray | None]:
    """Residual I_r − (gain·I + bias) per pixel (N,), the gain (per pixel (N,), or 1.0) and the
    shading's coefficients ((2,) or (6,), None without shading).

    ``shading``: ``none`` (no gain and bias), ``global`` (one pair per frame)
    or ``planar`` (a pair that is a linear function of the pixel's position on
    the face: a light moving over it, a shadow's edge). The gain and bias are fitted
    robustly: a first residual from ``previous`` (the coefficients of this
    reference on the previous frame) or, without them, from one pair weighted by
    ``prior`` (F,), the triangles' visibility on the previous frame; then the
    model's with pixels of large residual after it weighed down (a Cauchy
    weight at 2.5 robust standard deviations), drawn towards ``previous``
    (:func:`_ridge_solve`): the previous frame's coefficients stand in for the
    pixels it found covered (visibility below 0.5), weighing ``inertia`` times
    their share over the clear pixels' share of the frame's own information. A
    hand coming in would have the planes lean towards it — its triangles would
    match, the face's residuals grow and the occlusion weights (their robust
    scale) lose the hand; on a clear face the fit is the frame's own, so a
    gain that changes from frame to frame is followed without lag.
    """
    value = s[:, 0]
    if shading == "none" or len(value) <= 6:
        return ref.intensity - value, 1.0, None
    weights = np.ones(len(value)) if prior is None else np.asarray(prior, np.float64)[ref.table.triangle]
    if prior is not None and previous is not None:
        covered = np.count_nonzero(weights < 0.5) / len(weights)
        inertia *= covered / max(1.0 - covered, 1e-3)
    else:
        inertia = 0.0
    first = _gain_bias(value, ref.intensity, weights) if previous is None else previous
    r = ref.intensity - apply_shading(ref, value, first)[0]
    scale = robust_scale(r)
    robust = weights / (1.0 + (r / (2.5 * scale)) ** 2)
    if shading == "planar":
        coefficients = _planar_gain_bias(value, ref.intensity, robust, ref.shading_products,
                                         ref.shading_basis, previous, inertia)
    else:
        coefficients = _gain_bias(value, ref.intensity, robust, previous, inertia)
    shaded, gain = apply_shading(ref, value, coefficients)
    return ref.intensity - shaded, gain, coefficients


def _scaled_rows(a: np.ndarray, w: np.ndarray | float) -> np.ndarray:
    """(N, 2) float64: the rows of ``a`` (N, 2), strided or not, times ``w`` (N,) or a float, a column at
    a time — the products of ``a * w[:, None]``, without numpy's loop over a length-2 inner axis
    (ten times slower for a few thousand rows)."""
    out = np.empty((len(a), 2))
    np.multiply(a[:, 0], w, out=out[:, 0])
    np.multiply(a[:, 1], w, out=out[:, 1])
    return out


def _pixel_cost(ref: Reference, r: np.ndarray) -> float:
    return float(r @ r)


def _pixel_terms(ref: Reference, r: np.ndarray, g: np.ndarray, f: int) -> tuple[np.ndarray, np.ndarray]:
    gx, gy = g[:, 0], g[:, 1]
    gg = np.empty((len(g), 3))
    np.multiply(gx, gx, out=gg[:, 0])
    np.multiply(gx, gy, out=gg[:, 1])
    np.multiply(gy, gy, out=gg[:, 2])
    moments = (ref.pair_matrix @ gg).reshape(6, f, 3).transpose(1, 0, 2)
    return -_per_vertex(ref.bary_matrix @ _scaled_rows(g, r), f), moments


def _pixel_trace(ref: Reference, g: np.ndarray) -> float:
    """The trace of the per-pixel term's Gauss–Newton Hessian: Σ_pixels Σ_k β_k² |g|²."""
    gx, gy = g[:, 0], g[:, 1]
    return float(ref.bary_square @ (gx * gx + gy * gy))


def _sum_cost(ref: Reference, r: np.ndarray) -> float:
    rt = (ref.sum_matrix @ r) * ref.triangle_scale
    return float(rt @ rt)


def _sum_terms(ref: Reference, r: np.ndarray, g: np.ndarray, f: int) -> tuple[np.ndarray, np.ndarray]:
    ut = _per_vertex(ref.bary_matrix @ g, f) * ref.triangle_scale
    rt = (ref.sum_matrix @ r) * ref.triangle_scale
    return -ut * rt[:, None], ut[:, :, None] * ut[:, None, :]


def _normalised_cost(ref: Reference, r: np.ndarray) -> float:
    return float(r @ r - ((ref.sum_matrix @ r) ** 2 / np.maximum(ref.table.counts, 1)).sum())


def _normalised_terms(ref: Reference, r: np.ndarray, g: np.ndarray, f: int) -> tuple[np.ndarray, np.ndarray]:
    gt, moments = _pixel_terms(ref, r, g, f)
    blocks = _blocks_from_moments(moments)
    u_sum = _per_vertex(ref.bary_matrix @ g, f)
    n_t = np.maximum(ref.table.counts, 1).astype(np.float64)
    blocks -= u_sum[:, :, None] * u_sum[:, None, :] / n_t[:, None, None]
    gt += u_sum * ((ref.sum_matrix @ r) / n_t)[:, None]
    return gt, blocks


@dataclass(frozen=True)
class DataTerm:
    """A photometric data term: a variant of the mesh tracker, chosen once (``LMParams.data_term``).

    Attributes
    ----------
    cost : callable (Reference, r (N,)) -> float
        E_data of one reference from its per-pixel residuals.
    terms : callable (Reference, r (N,), g (N, 2), F) -> (gradient (F, 6), Hessian part)
        Per-triangle gradient and Gauss–Newton blocks (F, 6, 6) (dof order
        2k + axis) from the residuals and the image gradients (gain applied),
        or with ``moments`` the pair moments (F, 6, 3) the blocks are made of
        (:meth:`MeshModel.moments_to_bands`).
    per_pixel : bool
        Whether its residuals are per pixel, so per-pixel robust weights
        (Huber) apply.
    trace : callable (Reference, g (N, 2)) -> float, or None
        The trace of its Hessian without the blocks (a cost-only evaluation
        needs it to scale the smoothness); None: computed from the blocks.
    occlusion : bool
        Whether the per-triangle Cauchy weights of occlusion handling apply
        (they replace the cost with their own).
    moments : bool
        Whether ``terms`` gives the pair moments instead of the blocks.
    """

    cost: Callable[[Reference, np.ndarray], float]
    terms: Callable[[Reference, np.ndarray, np.ndarray, int], tuple[np.ndarray, np.ndarray]]
    per_pixel: bool
    occlusion: bool
    trace: Callable[[Reference, np.ndarray], float] | None = None
    moments: bool = False


DATA_TERMS: dict[str, DataTerm] = {
    "per_pixel": DataTerm(_pixel_cost, _pixel_terms, per_pixel=True, occlusion=True, trace=_pixel_trace,
                          moments=True),
    "triangle_sum": DataTerm(_sum_cost, _sum_terms, per_pixel=False, occlusion=False),
    "normalised": DataTerm(_normalised_cost, _normalised_terms, per_pixel=True, occlusion=False),
}
"""The data terms by name: ``per_pixel`` (Sibbing et al.), ``triangle_sum`` (the paper, eqs. 2–3),
``normalised`` (per pixel after subtracting each triangle's mean). A new one is a ``DataTerm`` here
and a value of ``LMParams.data_term``."""


@dataclass(frozen=True)
class Sampled:
    """One reference's frame samples at given vertex positions, and its residual after the gain and bias.

    Attributes
    ----------
    samples : ndarray, (N, 3) float64
        [I, ∂I/∂x, ∂I/∂y] at the warped reference pixels.
    residual : ndarray, (N,) float64
        I_r − (gain·I + bias).
    gain : ndarray, (N,) float64, or float
        The gain per pixel (planar shading), one gain (global) or 1.0 (none).
    shading : ndarray, (6,) or (2,) float64, or None
        The gain and bias's coefficients (planar: the gain's plane, then the
        bias's; global: gain, bias); None without shading.
    """

    samples: np.ndarray
    residual: np.ndarray
    gain: np.ndarray | float
    shading: np.ndarray | None = None


def sample_residuals(refs: list[Reference], stack: FrameStack, x: np.ndarray, shading: str,
                     prior: np.ndarray | None = None, previous: list[np.ndarray | None] | None = None,
                     inertia: float = 0.0) -> list[Sampled]:
    """Per reference, the samples and residuals at (V, 2) positions (what :func:`data_terms` starts
    from: a start's evaluation is reused there). ``previous``: per reference, its shading
    coefficients on the previous frame (``Sampled.shading``) or None; with ``inertia`` > 0 this
    frame's are drawn towards them (:func:`_photometric_residual`)."""
    out = []
    for k, ref in enumerate(refs):
        s = stack.sample(ref.table.warp(x)).astype(np.float64)
        last = None if previous is None else previous[k]
        out.append(Sampled(s, *_photometric_residual(ref, s, shading, prior, last, inertia)))
    return out


def data_cost(refs: list[Reference], residuals: list[np.ndarray], term: DataTerm) -> float:
    """E_data alone from the residuals of :func:`sample_residuals` (no derivatives): to pick a start."""
    return float(sum(term.cost(ref, r) for ref, r in zip(refs, residuals, strict=True)))


def residual_scale(residuals: list[np.ndarray]) -> float:
    """Robust standard deviation (:func:`robust_scale`) of the residuals of :func:`sample_residuals`."""
    return robust_scale(np.concatenate(residuals))


def data_terms(model: MeshModel, refs: list[Reference], stack: FrameStack, x: np.ndarray,
               term: DataTerm, shading: str, robust: float = 0.0,
               occlusion: tuple[float, float] | None = None, prior: np.ndarray | None = None,
               derivatives: bool = True, sampled: list[Sampled] | None = None
               ) -> tuple[float, np.ndarray | None, np.ndarray | float, np.ndarray | None]:
    """Cost, gradient (n,) and Gauss–Newton Hessian (the model's upper band storage, (bandwidth + 1, n))
    of E_data at (V, 2) positions.

    ``occlusion`` = (c, σ) makes the per-pixel term robust per triangle: a
    triangle whose pixels' RMS residual is ``z`` robust standard deviations
    σ costs ``n σ² c² log(1 + z²/c²)`` (a Cauchy loss of width ``c`` on the
    triangle, ``n`` its pixels) instead of ``n σ² z²``, so a triangle that does
    not match at all — a hand over it, hair — weighs little, while a merely
    misaligned one keeps pulling towards alignment. Its Gauss–Newton weight
    ``1 / (1 + z²/c²)`` is returned per triangle (F,) (the last reference's;
    None without ``occlusion``): the triangle's visibility. ``prior`` (F,)
    weighs the gain and bias fit (:func:`_photometric_residual`).
    ``derivatives=False`` (a term with a ``trace``) skips the gradient
    (None) and the Hessian, and gives the Hessian's trace (float) in its place.
    ``sampled`` (:func:`sample_residuals` at ``x``, with the same ``shading``
    and ``prior``) saves sampling the frame and fitting the gain and bias again.
    """
    f = len(model.mesh.triangles)
    derivatives = derivatives or term.trace is None
    cost, grad, hessian, trace = 0.0, np.zeros(model.n), None, 0.0
    visibility = None
    for ref, done in zip(refs, sampled or sample_residuals(refs, stack, x, shading, prior), strict=True):
        r, g = done.residual, _scaled_rows(done.samples[:, 1:], done.gain)
        robust_cost = None
        if occlusion is not None and term.occlusion:
            c, sigma = occlusion
            n_t = np.maximum(ref.table.counts, 1)
            z2 = np.bincount(ref.table.triangle, weights=r * r, minlength=f) / (n_t * sigma**2)
            visibility = 1.0 / (1.0 + z2 / c**2)
            robust_cost = float((n_t * sigma**2 * c**2 * np.log1p(z2 / c**2)).sum())
            w = np.sqrt(visibility).take(ref.table.triangle)
            g, r = _scaled_rows(g, w), r * w
        if robust > 0 and term.per_pixel:
            scale = 1.4826 * float(np.median(np.abs(r - np.median(r)))) + 1e-6
            w = np.sqrt(np.minimum(1.0, robust * scale / np.maximum(np.abs(r), 1e-12)))
            g, r = _scaled_rows(g, w), r * w
        cost += term.cost(ref, r) if robust_cost is None else robust_cost
        if not derivatives:
            trace += term.trace(ref, g)
            continue
        gt, more = term.terms(ref, r, g, f)
        hessian = more if hessian is None else hessian + more
        grad += np.bincount(model.dof.ravel(), weights=gt.ravel(), minlength=model.n)
    if not derivatives:
        return cost, None, trace, visibility
    if hessian is None:
        return cost, grad, np.zeros((model.bandwidth + 1, model.n), order="F"), visibility
    bands = model.moments_to_bands(hessian) if term.moments else model.blocks_to_bands(hessian)
    return cost, grad, bands, visibility
