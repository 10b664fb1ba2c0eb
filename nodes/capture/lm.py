"""Levenberg–Marquardt mesh tracking of one frame (SPEC §2.3, eq. 5): ``E = E_data + λ E_smooth``.

:class:`LMParams` names the variants (each an ablation axis);
:func:`track_frame` refines the vertex positions from the best of several
starting points with damped Gauss–Newton steps solved in band storage.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
from nodeflow_capture.capture.folds import folded, limit_step
from nodeflow_capture.capture.mesh_model import MeshModel
from nodeflow_capture.capture.photometric import (
    DATA_TERMS,
    DataTerm,
    Reference,
    data_cost,
    data_terms,
    frame_stack,
    residual_scale,
    sample_residuals,
)
from nodeflow_capture.geometry import rms_radius
from nodeflow_capture.types import Frame
from pydantic import BaseModel, ConfigDict, Field, field_validator


class LMParams(BaseModel):
    """Variants and settings of the mesh tracker (each one an ablation axis)."""

    model_config = ConfigDict(extra="forbid")
    data_term: Literal["triangle_sum", "per_pixel", "normalised"] = Field(
        "per_pixel", description="photometric residual: per triangle sum, per pixel, or zero-mean")
    reference: Literal["previous", "first", "both", "keyframes"] = Field(
        "first", description="compare with the previous frame, the mesh's first frame, both, or the "
        "closest of a few keyframes taken where the mesh agreed with the landmark estimate")
    keyframes: int = Field(6, ge=1, description="most keyframes kept (reference: keyframes)")
    keyframe_spacing: float = Field(0.04, gt=0, description="a new keyframe differs from all kept ones by "
                                    "this RMS distance of the normalised feature shapes")
    keyframe_agreement: float = Field(0.03, gt=0, description="a keyframe is taken only where the feature "
                                      "vertices are within this share of the RMS radius of the landmark "
                                      "estimate (median) and the mesh is visible")
    smoothness: Literal["eq4", "vector", "harmonic"] = Field(
        "harmonic", description="eq. 4 as written or umbrella (both on the frame-to-frame motion), or "
        "the cotangent Laplacian of the deformation from the mesh's reference")
    lam: float = Field(3.0, ge=0, description="smoothness weight, relative to the data curvature, on a "
                       "frame whose tracking error is lam_at")
    lam_at: float = Field(0.25, ge=0, description="the smoothness weight follows the tracking's own "
                          "per-frame error (RMS residual over data curvature, share of the landmark fit's "
                          "error anchor_sigma): lam where it is this, in proportion around it within "
                          "lam_range (0: always lam)")
    lam_range: tuple[float, float] = Field((0.25, 5.0), description="least and most multiple of lam the "
                                           "weight takes (lam_at)")
    boundary_shape: float = Field(1.0, ge=0, description="harmonic: weight of the boundary vertices' "
                                  "deformation from their neighbours' affine motion (0: the boundary "
                                  "is only kept smooth from frame to frame)")
    parallax: float = Field(0.9, ge=0, le=1, description="harmonic: share of a head turn's parallax (each "
                            "vertex's move by its depth, nose before cheeks; the depth estimated from the "
                            "tracked motion, nodeflow_capture.capture.parallax) the smoothness leaves free "
                            "once the estimate is a head's relief, less on a frame the image is less sure "
                            "of (parallax_free; 0: only affine motion is free)")
    covered_stiffness: float = Field(6.0, ge=0, description="harmonic: the smoothness rows of a vertex the "
                                     "previous frame found covered weigh up to 1 + this (covered_weights: "
                                     "under a hand a vertex keeps the reference shape, its affine motion and "
                                     "parallax free; 0: one weight everywhere)")
    covered_below: float = Field(0.25, gt=0, le=1, description="visibility under which a vertex counts as "
                                 "covered, fully at 0 (an expression's change of appearance leaves most "
                                 "vertices of a real face at 0.3-0.9)")
    markup: str = Field("capture44", description="markup of the mesh's feature points (parallax: its 'nose' "
                        "group)")
    iterations: int = Field(2, ge=1, le=100, description="most LM iterations per frame")
    initial_guess: Literal["laplacian", "previous_velocity", "zero"] = Field(
        "laplacian", description="start from the Laplacian guess, constant velocity, or no motion")
    photometric: bool = Field(True, description="fit a gain and bias between the reference and the frame")
    shading: Literal["global", "planar"] = Field("planar", description="with photometric: one gain and "
                                                 "bias per frame, or each a plane over the face (a light "
                                                 "moving over it)")
    shading_inertia: float = Field(1.0, ge=0, description="with photometric and occlusion: the previous "
                                   "frame's gain and bias stand in for the pixels it found covered, this "
                                   "many times their weight in the fit (a hand coming in does not bend "
                                   "them; 0: each frame's fit on its own)")
    eps: float = Field(0.05, gt=0, description="smoothing of the norm in eq. 4, px")
    pixel_step: int = Field(2, ge=1, le=8, description="use every n-th reference pixel in x and y")
    max_pixels: int = Field(15000, ge=0, description="most reference pixels: a larger face is sampled "
                            "more sparsely, so its cost per frame stays bounded (0: no limit)")
    tolerance: float = Field(0.05, gt=0, description="stop when no vertex moves more than this, px")
    min_gradient: float = Field(0.0, ge=0, description="use only reference pixels with a gradient of "
                                "at least this, gray levels/px (flat pixels add cost, little information)")
    anchor_weight: float = Field(10.0, ge=0, description="weight of the landmark anchor on the feature "
                                 "vertices, relative to the data curvature (0: none)")
    anchor_sigma: float = Field(0.05, gt=0, description="the landmark fit's per-point error, share of "
                                "the anchor points' RMS radius")
    anchor_full_at: float = Field(0.45, ge=0, description="the anchor has its full weight once the "
                                  "tracking's own per-frame error (RMS residual over data curvature) "
                                  "reaches this share of the landmark fit's; below, its weight falls in "
                                  "proportion (0: always full)")
    anchor_slack: float = Field(0.06, ge=0, description="free radius around each anchor point, share of "
                                "the anchor points' RMS radius")
    anchor_width: float = Field(0.15, gt=0, description="Cauchy width of the anchor term beyond the "
                                "slack, share of the anchor points' RMS radius")
    fold_free: bool = Field(True, description="orientation-preserving steps: no triangle inverts or "
                            "shrinks below min_area_ratio of its reference area (false: the paper's LM)")
    min_area_ratio: float = Field(0.02, ge=0, lt=1, description="smallest share of its reference area a "
                                  "triangle may shrink to (fold_free)")
    occlusion: float = Field(1.5, ge=0, description="per-triangle Cauchy width, in robust std of the "
                             "residual: triangles that do not match (a hand, hair) weigh little and their "
                             "vertices follow the smoothness (per_pixel data term; 0: least squares)")
    robust: float = Field(0.0, ge=0, description="Huber threshold in robust std of the residual "
                          "(pixels that do not match — teeth, silhouette — weigh less); 0: least squares")

    @field_validator("lam_range")
    @classmethod
    def _ordered(cls, bounds: tuple[float, float]) -> tuple[float, float]:
        if not 0 <= bounds[0] <= bounds[1]:
            raise ValueError(f"lam_range must be two multiples 0 <= least <= most, got {list(bounds)}")
        return bounds


def anchor_term(model: MeshModel, x: np.ndarray, anchor: np.ndarray, slack: float,
                width: float, weights: np.ndarray | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Cost, gradient (n,) and Gauss–Newton diagonal (n,) of the anchor term at (V, 2) positions.

    For each feature vertex ``h`` with anchor point ``a_h`` (H, 2), the
    distance beyond a free radius ``slack`` (px), ``r_h = max(0, ‖x_h − a_h‖ − slack)``,
    costs ``c² log(1 + r_h² / c²)`` (a Cauchy loss of width ``c`` px). Within
    the slack the photometric tracking alone decides (the anchor's own noise
    does not reach a well-tracked face); beyond it the anchor pulls, and a
    feature vertex the anchor gets badly wrong is barely pulled. The
    Gauss–Newton weight is ``r / (‖x_h − a_h‖ (1 + r²/c²))`` (iteratively
    reweighted, positive). ``weights`` (H,) scale each point's term (e.g. its
    visibility: a covered point's landmark estimate is a guess).
    """
    h = model.mesh.feature_index
    d = x.take(h, axis=0) - anchor
    dist = np.sqrt((d**2).sum(axis=1))
    r = np.maximum(dist - slack, 0.0)
    q = 1.0 + r**2 / width**2
    k = np.ones(len(h)) if weights is None else np.asarray(weights, np.float64)
    w = k * r / np.maximum(dist, 1e-9) / q
    grad = np.zeros(model.n)
    diag = np.zeros(model.n)
    grad[2 * h], grad[2 * h + 1] = w * d[:, 0], w * d[:, 1]
    diag[2 * h] = diag[2 * h + 1] = w
    return float(width**2 * (k * np.log(q)).sum()), grad, diag


def tracking_error(noise: float, curvature: float, radius: float, params: LMParams) -> float:
    """The tracking's own per-vertex error on a frame, as a share of the landmark fit's.

    ``noise`` (gray levels) is the RMS photometric residual at the start of
    the frame's search — image noise, appearance unlike the reference, an
    occluder all count — and ``curvature`` (gray levels² / px²) the mean of
    the data term's Hessian diagonal, so ``noise / √curvature`` (px) is the
    per-vertex error the image leaves the tracking; the landmark fit's is
    ``anchor_sigma · radius`` (``radius``: the feature points' RMS radius,
    px). Measured (median over the frames): 0.015 on the 2D synthetic
    clips, 0.07–0.08 on the 640x480 3D renders (0.13 with the hand, up to
    0.5 while it covers the face), 0.33 on ``single_face``, 0.55 on the
    176x144 render and 1.1 on ``carphone``.
    """
    return float(noise / np.sqrt(max(curvature, 1e-12)) / (params.anchor_sigma * max(radius, 1e-9)))


def smoothness_share(error: float, params: LMParams) -> float:
    """The multiple of ``lam`` the smoothness weighs on a frame whose :func:`tracking_error` is ``error``.

    ``error / lam_at`` within ``lam_range`` (1 with ``lam_at`` 0): the prior
    weighs more where the image says less, as a posterior's would with the
    data term's noise. A fixed weight cannot suit both ends: a crisp render
    of a turning head is not a smooth 2D deformation (the nose's parallax,
    the far cheek's foreshortening) and wants less (the 3D clips' p95 with a
    fixed ``lam`` 1: 1.38 px, 3: 1.53, 10: 2.09), a blurred low-resolution
    clip wants more (the real clips 4.11 %, 3.73 %, 3.56 % NME). With the
    defaults (``lam`` 3, ``lam_at`` 0.25, 0.25–5): the 3D head turn's visible
    vertices 0.25 / 1.34 → 0.17 / 1.02 px, the moving light's 1.54 → 1.34,
    the hand's 3.48 → 3.39 and its covered vertices 10 frames after it
    1.42 → 1.03 px p95, 176x144 1.32 → 1.36; carphone 4.10 → 3.81 % NME,
    single_face 3.34 → 3.28 %; the 2D synthetic clips (error 0.015, so
    ``lam`` 0.75) 0.057 / 0.306 → 0.066 / 0.200 px and 0.062 / 0.294 →
    0.079 / 0.196 (astronaut, afw: their true motion is a smooth 2D warp, so
    the prior's full weight lowered their median). The stereo graphs fix the
    weight on both views (``lam_at`` 0): a weight each view sets from its own
    image decorrelates their errors, whose difference is the depth.
    """
    if params.lam_at <= 0:
        return 1.0
    low, high = params.lam_range
    return float(np.clip(error / params.lam_at, low, high))


def parallax_free(error: float, params: LMParams) -> float:
    """The multiple (0..1] of ``parallax`` left free on a frame whose image is ``error`` sure.

    ``error`` is the :func:`tracking_error` of the image's sharpness — from
    the robust scale of the residual, which a hand over part of the face
    hardly moves, not its RMS. ``1 / smoothness_share²`` capped at 1: the
    depth's parallax is left free in proportion to the image's precision
    (its error's inverse square) once the image is less sure than where
    the smoothness has ``lam``'s weight; a crisp frame leaves all of
    ``parallax`` free. On a blurred low-resolution face the image cannot
    place a freed nose, and the smoothness's hold on it is what keeps it
    from the noise (the multiple from the robust scale: 4 on carphone's
    median frame, 2.1 at 176x144, 0.25–0.6 on the 3D head turn and the 3D
    hand). Measured with ``parallax`` 0.9: the full
    share (multiple 1 on every frame) carphone 3.79 → 3.89 % NME, worst
    valid frame 9.0 → 10.0 %; scaled by ``1 / smoothness_share`` 3.83 %
    (9.05); by its square 3.80 % (9.00), and from the robust scale 3.82 %
    (9.01) — while the 3D head turn keeps its 0.74 px p95. The RMS would
    count the hand: while it covers the face the multiple rises to 2 and
    the parallax, which carries the covered vertices, is a quarter free
    (3D hand 1.95 / 2.23 / 2.07 px p95, its covered vertices 10 frames
    after it 0.90 / 0.84 / 0.83 px; from the robust scale 1.85 / 2.13 /
    1.91 and 0.82 / 0.81 / 0.82, as with the full share).
    """
    return min(1.0, 1.0 / smoothness_share(error, params)) ** 2


def covered_weights(visibility: np.ndarray, params: LMParams) -> np.ndarray:
    """(V,) weights ≥ 1 of each vertex's harmonic smoothness rows from its visibility (V,) 0..1.

    ``1 + covered_stiffness · clip((covered_below − v) / covered_below, 0, 1)``:
    1 for a vertex seen at least ``covered_below``, ``1 + covered_stiffness``
    for one fully covered. Nothing under a hand measures how the face bends
    there, yet what the occlusion weights leave of the hand's pixels bends it;
    stiffer rows keep a covered patch in the reference shape (its affine
    motion and a head turn's parallax still free), which on a face is nearer
    the truth. On the 3D hand clip (texture 1, frames the hand covers) the
    covered vertices' mean error fell from 3.7–9.1 to 2.8–7.8 px and the p95
    of the visible vertices next to them from 5.5–9.2 to 3.3–7.9 px; a hand
    whose pixels move like skin drags a stiff patch as a whole, its covered
    vertices less (tests: 5.7 → 3.1 px) but its visible neighbours no less.
    Measured on 4 3D clips, the hand's three textures and the two real clips
    (weight 7 below 0.25): the hand's visible vertices 1.85 / 2.13 / 1.91 →
    1.74 / 1.89 / 1.81 px p95, its covered vertices 10 frames after it 0.82 /
    0.81 / 0.82 → 0.86 / 0.79 / 0.82, carphone 3.82 → 3.79 % NME, single_face
    3.27 % either way, the head turn, light and 176x144 clips within 0.01 px.
    Counted below 1 (any vertex less than fully seen) it stiffened real faces
    wherever an expression changes their appearance, most vertices of
    single_face being seen 0.3–0.9: 3.36 % at weight 4, 3.32 % below 0.5.
    """
    v = np.asarray(visibility, np.float64)
    below = params.covered_below
    return 1.0 + params.covered_stiffness * np.clip((below - v) / below, 0.0, 1.0)


def anchor_share(error: float, params: LMParams) -> float:
    """Share of the anchor's weight (0..1] on a frame whose :func:`tracking_error` is ``error``.

    The share is ``error / anchor_full_at``, capped at 1: the
    fit weighs fully where the image says little (a 176x144 clip, blur,
    compression, a hand over the face) and little where the match is crisp
    — where its own errors (a turned face's fit keeps a frontal proportion)
    would only pull a well-tracked mesh away.
    """
    if params.anchor_full_at <= 0:
        return 1.0
    return float(min(1.0, error / params.anchor_full_at))


def search_box(positions: list[np.ndarray], shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) px: the bounding box of (V, 2) vertex positions with room for a frame's motion.

    The margin (a fifth of the box's size, at least 16 px) bounds how far LM
    may move a vertex from its start within a frame and still see the image.
    """
    points = np.concatenate(positions)
    lo, hi = points.min(axis=0), points.max(axis=0)
    margin = max(16.0, 0.2 * float(max(hi - lo)))
    h, w = shape
    x0, y0 = np.clip(np.floor(lo - margin), 0, [w - 1, h - 1]).astype(int)
    x1, y1 = np.clip(np.ceil(hi + margin), 0, [w - 1, h - 1]).astype(int)
    return int(x0), int(y0), int(x1), int(y1)


def track_frame(model: MeshModel, refs: list[Reference], frame: Frame, starts: list[np.ndarray],
                x_prev: np.ndarray, params: LMParams,
                anchor: np.ndarray | None = None, anchor_weights: np.ndarray | None = None,
                prior: np.ndarray | None = None, term: DataTerm | None = None,
                smoothness: tuple[Callable, float, np.ndarray | None] | None = None,
                shading_prior: list[np.ndarray | None] | None = None
                ) -> tuple[np.ndarray, float, np.ndarray | None, list[np.ndarray | None]]:
    """Refine (V, 2) positions by Levenberg–Marquardt from the best of ``starts``, folding no triangle.

    Returns (positions, final cost, per-triangle visibility (F,) in [0, 1]
    or None without occlusion handling, each reference's gain and bias
    coefficients at the positions — ``Sampled.shading``, what the next frame's
    ``shading_prior`` is: the fit is drawn towards them by ``shading_inertia``).
    Starting from the candidate of lowest
    photometric cost (a residual evaluation each, no derivatives) keeps a bad
    initial guess — a feature point that jumped — from leading LM into a
    wrong local minimum. ``anchor`` (H, 2), an independent landmark estimate
    of this frame, adds :func:`anchor_term` on the feature vertices (each
    scaled by ``anchor_weights`` (H,), when given), weighted by
    ``anchor_weight`` times the data curvature at the start times
    :func:`anchor_share`; the smoothness weighs ``lam`` times
    :func:`smoothness_share` (both from the :func:`tracking_error` at the
    start, per-pixel data terms; ``lam`` alone otherwise) and, with a depth
    (:meth:`MeshModel.set_parallax`), leaves :func:`parallax_free` of its
    share of the parallax free (from the residual's robust scale where
    occlusion is handled, its RMS otherwise); ``prior`` (F,), the
    triangles' visibility on the previous frame, keeps covered pixels out of
    the gain and bias fit, and ``shading_prior`` (per reference, its gain and bias coefficients on
    the previous frame, or None) draws this frame's. ``term`` and ``smoothness`` (the bound form, its
    trace and its Hessian's low-rank part, :meth:`MeshModel.smoothness`) are the variant's functions, chosen
    once by the caller; by default looked up from ``params``. Every
    step is limited (:func:`~nodeflow_capture.capture.folds.limit_step`) so that no
    triangle shrinks below ``min_area_ratio`` of its reference area: a start
    that folds is replaced by the step towards it from ``x_prev``, so a
    fold-free mesh stays fold-free.
    """
    x_prev = np.asarray(x_prev, np.float64)
    u = model.bandwidth

    term = DATA_TERMS[params.data_term] if term is None else term
    smooth, trace, downdate = model.smoothness(params.smoothness) if smoothness is None else smoothness

    def sample(pos: np.ndarray) -> list:
        return sample_residuals(refs, stack, pos, shading, prior, shading_prior, params.shading_inertia)

    def evaluate(pos: np.ndarray, derivatives: bool = True, sampled: list | None = None
                 ) -> tuple[float, np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None,
                            list]:
        """Cost, gradient, Hessian bands, the Hessian's low-rank part less than its bands (None: none),
        visibility and samples at ``pos``; without ``derivatives`` (the last candidate, whose cost
        alone decides) the gradient and bands are None when the data term gives its trace without
        them; ``sampled``: the frame's samples there, when known."""
        sampled = sample(pos) if sampled is None else sampled
        cost, grad, bands, seen = data_terms(model, refs, stack, pos, term, shading,
                                             params.robust, occlusion, prior, derivatives, sampled)
        if grad is None:
            bands, curvature = None, bands / model.n  # the trace: the mean of the Hessian's diagonal
        else:
            curvature = float(bands[u].mean())
        nonlocal anchor_scale, lam, error, free
        if error is None and noise is not None:
            error = tracking_error(noise, curvature, radius, params)
            lam = params.lam * smoothness_share(error, params)
            # the image's sharpness: the error with the residual's robust scale for its RMS
            free = parallax_free(error * sharp_noise / max(noise, 1e-12), params)
        low = None
        if lam > 0:
            scale = lam * max(curvature, 1e-12) / trace
            sc, sg, sh = smooth(pos, x_prev, params.eps) if downdate is None else \
                smooth(pos, x_prev, params.eps, free)
            cost = cost + scale * sc
            if bands is not None:
                grad = grad + scale * sg
                bands += scale * sh  # bands are this evaluation's own array
                if downdate is not None:
                    low = np.sqrt(scale * free) * downdate
        if anchor_scale < 0:
            share = anchor_share(error, params) if error is not None else 1.0
            anchor_scale = params.anchor_weight * max(curvature, 1e-12) * share
        if anchor_scale:
            ac, ag, adiag = anchor_term(model, pos, anchor, slack, width, anchor_weights)
            cost = cost + anchor_scale * ac
            if bands is not None:
                grad = grad + anchor_scale * ag
                bands[u, model.rank] += anchor_scale * adiag
        return cost, grad, bands, low, seen, sampled

    shading = params.shading if params.photometric else "none"
    anchor_scale, width, slack, radius, noise, error, lam = 0.0, 1.0, 0.0, 1.0, None, None, params.lam
    free, sharp_noise = 1.0, 0.0
    anchored = anchor is not None and params.anchor_weight > 0
    if anchored:
        anchor = np.asarray(anchor, np.float64)
        radius = rms_radius(anchor)
        width, slack = params.anchor_width * radius, params.anchor_slack * radius
        anchor_scale = -1.0  # set from the data curvature at the start (below), then kept
    triangles, areas, ratio = model.mesh.triangles, model.reference_areas, params.min_area_ratio
    candidates = [np.asarray(s, np.float64) for s in starts]
    stack = frame_stack(frame, search_box(candidates + [x_prev], frame.shape))
    robust_data = params.occlusion > 0 and term.occlusion
    sampled = None
    if len(candidates) > 1 or robust_data:
        each = [sample(c) for c in candidates]
        best = int(np.argmin([data_cost(refs, [s.residual for s in e], term) for e in each])
                   ) if len(candidates) > 1 else 0
        x, sampled = candidates[best], each[best]
    else:
        x = candidates[0]
    if params.fold_free and folded(x, triangles, areas, ratio).any() \
            and not folded(x_prev, triangles, areas, ratio).any():
        x = x_prev + limit_step(x_prev, x - x_prev, triangles, areas, ratio)
        sampled = None
    x = x.copy()
    weigh_anchor = anchored and params.anchor_full_at > 0
    weigh_smoothness = params.lam > 0 and params.lam_at > 0
    measure = term.per_pixel and (weigh_anchor or weigh_smoothness)
    if (robust_data or measure) and sampled is None:
        sampled = sample(x)
    occlusion = None
    if robust_data:
        occlusion = (params.occlusion, residual_scale([s.residual for s in sampled]))
    if measure:
        if not anchored:  # the feature vertices give the scale the anchor points would
            radius = rms_radius(x[model.mesh.feature_index])
        noise = float(np.sqrt(np.mean(np.concatenate([s.residual for s in sampled]) ** 2)))
        sharp_noise = noise if occlusion is None else occlusion[1]
    cost, grad, bands, low, seen, sampled = evaluate(x, sampled=sampled)
    mu = 1e-3
    for iteration in range(params.iterations):
        diag = bands[u]
        floor = 1e-9 * max(float(diag.max()), 1.0)
        damped = diag + mu * np.maximum(diag, floor) + floor
        step = model.solve(bands, -grad, low, damped).reshape(-1, 2)
        if params.fold_free:
            step = limit_step(x, step, triangles, areas, ratio)
        candidate = x + step
        tried = evaluate(candidate, iteration < params.iterations - 1)
        if tried[0] < cost:
            x, (cost, grad, bands, low, seen, sampled) = candidate, tried
            mu = max(mu * 0.3, 1e-7)
            if np.abs(step).max() < params.tolerance:
                break
        else:
            mu *= 6.0
    return x, cost, seen, [done.shading for done in sampled]
