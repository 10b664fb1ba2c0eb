"""PointsInFrame: first-frame points checked against the frame they are meant for.

Points from a file (``-i points=FILE``) may belong to another image size or be
plain wrong. All of them outside the frame is an error naming the frame and
the points' extent; some outside are moved onto the frame's border (the
nearest pixel), reported by index in the run's report and marked in the
``clipped`` output, so no tracked vertex starts outside the image.

YAML::

    checked: {type: PointsInFrame, inputs: {frame: src.frame, init: init.points}}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.types import FRAME, POINTS, Frame

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output


def outside_frame(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(N,) bool: which (N, 2) points (x, y px) lie outside an image of ``shape`` (H, W)."""
    h, w = shape
    x, y = points[:, 0], points[:, 1]
    return ~(np.isfinite(points).all(axis=1) & (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1))


def clip_to_frame(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(N, 2) points moved onto the nearest pixel of an (H, W) image where they lie outside it."""
    h, w = shape
    return np.column_stack([np.clip(points[:, 0], 0, w - 1), np.clip(points[:, 1], 0, h - 1)])


class PointsInFrame(Node):
    """First-frame points checked against the frame: none outside is an error, some are clipped."""

    init = Input(POINTS, description="first-frame points, px")
    frame = Input(FRAME, description="the frame they belong to")
    points = Output(POINTS, description="the points, those outside moved onto the frame's border, px")
    clipped = Output(Array(("N",), "bool"), description="which points were outside the frame")

    def process(self, timestamp: int, init: np.ndarray, frame: Frame) -> dict[str, Any]:
        points = np.asarray(init, np.float32)
        shape = frame.shape
        outside = outside_frame(points, shape)
        if not np.isfinite(points).all():
            bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
            raise UserError(f"first-frame points {', '.join(map(str, bad[:10]))} are not finite numbers")
        if outside.all():
            lo, hi = points.min(axis=0), points.max(axis=0)
            raise UserError(f"all {len(points)} first-frame points lie outside the {shape[1]}x{shape[0]} "
                            f"frame (x {lo[0]:.0f}..{hi[0]:.0f}, y {lo[1]:.0f}..{hi[1]:.0f} px): "
                            "are they for another image size?")
        if outside.any():
            which = np.flatnonzero(outside)
            self.run.report.append(f"{self.id}: {len(which)} of {len(points)} first-frame points lay outside "
                                   f"the {shape[1]}x{shape[0]} frame and were moved onto its border "
                                   f"(points {', '.join(map(str, which))})")
            points = clip_to_frame(points, shape).astype(np.float32)
        return {"points": points, "clipped": outside}
