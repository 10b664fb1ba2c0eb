"""Pyramidal Lucas–Kanade per feature point with forward–backward confidence (SPEC §2.1).

Baker & Matthews 2004; OpenCV's ``calcOpticalFlowPyrLK`` on a crop around
the points, one call per window size (the paper: eyes 5x15, mouth 15x15).
"""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.types import Frame
from pydantic import BaseModel, ConfigDict, Field


class LKParams(BaseModel):
    """Parameters of the pyramidal LK search."""

    model_config = ConfigDict(extra="forbid")
    markup: str = Field("capture44", description="markup that names the point groups")
    windows: dict[str, tuple[int, int]] = Field(
        default_factory=lambda: {"eyes": (5, 15), "mouth": (15, 15)},
        description="search window (width, height) px per point group")
    default_window: tuple[int, int] = Field((15, 15), description="window of the other groups, px")
    levels: int = Field(3, ge=0, le=6, description="pyramid levels above the full image")
    iterations: int = Field(30, ge=1, description="LK iterations per level")
    epsilon: float = Field(0.03, gt=0, description="LK convergence threshold, px (far below the "
                           "particle filter's 0.7 px measurement sigma; 0.01 costs a sixth more)")
    fb_sigma: float = Field(0.5, gt=0, description="forward-backward error giving confidence e^-1/2, px")
    search_margin: int = Field(40, ge=0, description="largest motion searched beyond the pyramid, px")


def track_points(prev: Frame, cur: Frame, points: np.ndarray, groups: list[str],
                 params: LKParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Track (N, 2) points from ``prev`` to ``cur`` (on a crop around them, for speed).

    Returns
    -------
    points : ndarray, (N, 2) float32
        New positions (the old ones where LK failed).
    confidence : ndarray, (N,) float32
        ``exp(-fb² / 2σ²)``, 0 where LK failed.
    fb_error : ndarray, (N,) float32
        Forward–backward error, px (inf where LK failed).
    """
    pts = np.ascontiguousarray(points, np.float32).reshape(-1, 1, 2)
    win_max = max([*params.default_window, *(max(w) for w in params.windows.values())])
    margin = int(win_max + params.search_margin)
    h, w = cur.shape
    x0, y0 = np.maximum(np.floor(pts.reshape(-1, 2).min(axis=0)).astype(int) - margin, 0)
    x1, y1 = np.minimum(np.ceil(pts.reshape(-1, 2).max(axis=0)).astype(int) + margin + 1, [w, h])
    offset = np.float32([x0, y0])
    pyr_prev = prev.gray_u8[y0:y1, x0:x1]
    pyr_cur = cur.gray_u8[y0:y1, x0:x1]
    pts = pts - offset
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, params.iterations, params.epsilon)
    out = pts.copy()
    fb = np.full(len(pts), np.inf, np.float32)
    windows = np.array([tuple(params.windows.get(g, params.default_window)) for g in groups])
    for win in dict.fromkeys(map(tuple, windows.tolist())):
        idx = np.flatnonzero((windows == win).all(axis=1))
        fwd, st1, _ = cv2.calcOpticalFlowPyrLK(pyr_prev, pyr_cur, pts[idx], None, winSize=win,
                                               maxLevel=params.levels, criteria=criteria)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(pyr_cur, pyr_prev, fwd, None, winSize=win,
                                                maxLevel=params.levels, criteria=criteria)
        ok = (st1.ravel() == 1) & (st2.ravel() == 1)
        out[idx[ok]] = fwd[ok]
        gap = (back - pts[idx])[ok, 0]
        fb[idx[ok]] = np.sqrt((gap * gap).sum(axis=1))
    confidence = np.exp(-0.5 * (fb / params.fb_sigma) ** 2).astype(np.float32)
    return out.reshape(-1, 2) + offset, confidence, fb
