"""How the vertices an occluder covered come back after it leaves (a synthetic clip's hand)."""

from __future__ import annotations

import numpy as np


def covered_points(mask: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(N,) bool: which (N, 2) image positions (px) fall on a true pixel of the (H, W) ``mask``.

    Positions outside the image, or not finite, are not covered.
    """
    h, w = mask.shape
    p = np.asarray(xy, np.float64)
    ok = np.isfinite(p).all(axis=1)
    cols = np.rint(np.where(ok, p[:, 0], -1)).astype(np.int64)
    rows = np.rint(np.where(ok, p[:, 1], -1)).astype(np.int64)
    inside = ok & (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    out = np.zeros(len(p), bool)
    out[inside] = mask[rows[inside], cols[inside]]
    return out


class OcclusionRecovery:
    """Streaming record of the error of the vertices an occluder has covered, frame by frame.

    Each :meth:`add` (a tracked frame) marks the vertices on the occluder's
    pixels and keeps the median and 95th percentile of the error of every
    vertex covered so far — two numbers a frame. :meth:`summary` reads them
    after the occluder's last frame: the error 10 frames after it left and
    how many frames the median took to come within ``tolerance_px``.
    """

    def __init__(self, n_vertices: int, tolerance_px: float = 1.0, after: int = 10):
        self.ever = np.zeros(n_vertices, bool)
        self.tolerance, self.after = tolerance_px, after
        self.frames: list[int] = []
        self.covering: list[bool] = []
        self.median: list[float] = []
        self.p95: list[float] = []

    def add(self, frame: int, error: np.ndarray, covered: np.ndarray) -> None:
        """One tracked frame: its index, the per-vertex error (V,) px (NaN: not counted, e.g. hidden
        behind the nose) and which vertices are covered (V,)."""
        self.ever |= covered
        e = np.asarray(error, np.float64)[self.ever]
        e = e[np.isfinite(e)]
        self.frames.append(int(frame))
        self.covering.append(bool(covered.any()))
        self.median.append(float(np.median(e)) if e.size else float("nan"))
        self.p95.append(float(np.percentile(e, 95)) if e.size else float("nan"))

    def summary(self) -> dict | None:
        """The recovery figures, or None when the occluder covered no tracked vertex.

        ``left_frame`` is the first frame after the last one on which the
        occluder covered a vertex (as far as the tracked frames show);
        ``frames_tracked_after`` how many frames from it on were tracked (0:
        the tracking was lost before the occluder left, so the recovery is
        not measured and its figures are None).
        """
        if not self.ever.any():
            return None
        frames = np.asarray(self.frames)
        last = int(frames[np.asarray(self.covering)].max())
        after = frames > last
        out: dict = {"covered_vertices": int(self.ever.sum()), "left_frame": last + 1,
                     "frames_tracked_after": int(after.sum()),
                     f"median_px_{self.after}_frames_after": None, f"p95_px_{self.after}_frames_after": None,
                     f"frames_to_median_{self.tolerance:g}px": None}
        if not after.any():
            return out
        median, p95 = np.asarray(self.median)[after], np.asarray(self.p95)[after]
        since = frames[after] - (last + 1)
        at = np.flatnonzero(since == self.after)
        if at.size:
            out[f"median_px_{self.after}_frames_after"] = float(median[at[0]])
            out[f"p95_px_{self.after}_frames_after"] = float(p95[at[0]])
        back = np.flatnonzero(median <= self.tolerance)
        if back.size:
            out[f"frames_to_median_{self.tolerance:g}px"] = int(since[back[0]])
        return out
