"""Levenberg–Marquardt mesh tracking of one frame (SPEC §2.3, eq. 5): ``E = E_data + λ E_smooth``.

:class:`LMParams` names the variants (each an ablation axis);
:func:`track_frame` refines the vertex positions from the best of several
starting points with damped Gauss–Newton steps solved in band storage.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodes.capture.mesh_model import MeshModel
from nodes.capture.photometric import Reference, data_cost, data_terms
from nodes.types import Frame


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
