"""Drawing a tracked mesh over a frame (the overlay videos)."""

from __future__ import annotations

import cv2
import numpy as np

HIDDEN = (0, 165, 255)


def draw_mesh(bgr: np.ndarray, vertices: np.ndarray, triangles: np.ndarray,
              features: np.ndarray | None = None, colour: tuple[int, int, int] = (80, 220, 80),
              scale: int = 1, visibility: np.ndarray | None = None) -> np.ndarray:
    """The image with the mesh edges (and feature points) drawn, anti-aliased.

    With ``visibility`` (V,) in [0, 1], the triangles whose vertices are
    mostly hidden (mean below 0.5: covered, or not matching the reference)
    are drawn in orange (:data:`HIDDEN`).
    """
    out = bgr.copy()
    shift = 4
    pts = np.rint(np.asarray(vertices, np.float64) * (1 << shift)).astype(np.int32)
    hidden = (np.zeros(len(triangles), bool) if visibility is None
              else np.asarray(visibility)[triangles].mean(axis=1) < 0.5)
    cv2.polylines(out, list(pts[triangles[~hidden]]), True, colour, scale, cv2.LINE_AA, shift)
    if hidden.any():
        cv2.polylines(out, list(pts[triangles[hidden]]), True, HIDDEN, scale, cv2.LINE_AA, shift)
    if features is not None:
        for x, y in np.rint(np.asarray(features) * (1 << shift)).astype(np.int32):
            cv2.circle(out, (int(x), int(y)), 2 << shift, (40, 40, 255), -1, cv2.LINE_AA, shift)
    return out
