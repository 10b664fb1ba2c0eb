"""Error histograms and drift figures of a capture against ground truth."""

from __future__ import annotations

import numpy as np


class ErrorHistogram:
    """Streaming histogram of errors (px): exact count, percentiles to within ``bin`` px."""

    def __init__(self, bin_px: float = 0.0005, top_px: float = 50.0):
        self.bin = bin_px
        self.counts = np.zeros(int(top_px / bin_px) + 1, np.int64)
        self.n = 0
        self.max = 0.0

    def add(self, errors: np.ndarray) -> None:
        e = np.asarray(errors, np.float64).ravel()
        e = e[np.isfinite(e)]
        if e.size == 0:
            return
        idx = np.minimum((e / self.bin).astype(np.int64), len(self.counts) - 1)
        self.counts += np.bincount(idx, minlength=len(self.counts))
        self.n += e.size
        self.max = max(self.max, float(e.max()))

    def percentile(self, q: float) -> float:
        if self.n == 0:
            return float("nan")
        k = np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.n)
        return float(min((k + 0.5) * self.bin, self.max))

    def summary(self) -> dict[str, float]:
        return {"median": self.percentile(50), "p95": self.percentile(95), "max": self.max}

    def coarse(self, step_px: float = 0.01, top_px: float = 10.0) -> dict[str, list]:
        """The histogram re-binned to ``step_px`` up to ``top_px`` (the last bin holds the rest)."""
        edges = np.arange(0.0, top_px + step_px / 2, step_px)
        idx = np.minimum(np.round(edges / self.bin).astype(np.int64), len(self.counts))
        cum = np.concatenate([[0], np.cumsum(self.counts)])[idx]
        counts = np.diff(cum)
        counts[-1] += self.n - cum[-1]
        return {"edges": edges.round(6).tolist(), "counts": counts.tolist()}


def last_vs_frame10(per_frame_median: np.ndarray) -> float:
    """Median vertex error at the last frame / at frame 10 (the issue's drift figure)."""
    e = np.asarray(per_frame_median, np.float64)
    return float(e[-1] / e[10]) if len(e) > 11 and e[10] > 0 else float("nan")


def drift(per_frame_median: np.ndarray) -> float:
    """Median error over the last tenth of the frames / median error at frames 5–15."""
    e = np.asarray(per_frame_median, np.float64)
    if len(e) < 20:
        return float("nan")
    early = np.nanmedian(e[5:16])
    late = np.nanmedian(e[-max(len(e) // 10, 1):])
    return float(late / early) if early > 0 else float("nan")
