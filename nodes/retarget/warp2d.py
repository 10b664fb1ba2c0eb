"""Piecewise-affine warp of an image by a displaced triangle mesh (SPEC §5, Render2D's core).

Each output pixel inside a displaced triangle takes the colour of the point
with the same barycentric coordinates in the rest triangle (bilinear
interpolation, ``cv2.remap``); pixels outside the mesh keep the image. Per
frame: the displaced triangles are rasterised into a triangle-id image
(:func:`nodeflow_capture.capture.raster.triangle_labels`, only over the mesh's bounding box), the inverse
affine maps of all triangles are solved together, each pixel looks up its
triangle's map (pixels outside the mesh an identity), and one remap does the rest.
"""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.capture.raster import triangle_labels
from nodeflow_capture.errors import InputError


def inverse_affines(displaced: np.ndarray, rest: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F, 2, 3) maps taking points of each displaced triangle to the rest triangle (vertices (V, 2))."""
    ones = np.ones((len(triangles), 3, 1))
    src = np.concatenate([displaced[triangles], ones], axis=2)
    dst = rest[triangles]
    det = np.linalg.det(src)
    safe = np.abs(det) > 1e-9
    maps = np.zeros((len(triangles), 2, 3))
    maps[safe] = np.linalg.solve(src[safe], dst[safe]).transpose(0, 2, 1)
    return maps


class PiecewiseAffineWarp:
    """Warps ``image`` (H, W[, C]) from its rest mesh to displaced versions of it.

    Parameters
    ----------
    image : (H, W) or (H, W, C) uint8
    rest : (V, 2) float, px
        Mesh vertices on the image.
    triangles : (F, 3) int
    """

    def __init__(self, image: np.ndarray, rest: np.ndarray, triangles: np.ndarray):
        rest = np.asarray(rest, np.float64)
        triangles = np.asarray(triangles, np.intp)
        if rest.ndim != 2 or rest.shape[1] != 2 or triangles.ndim != 2 or triangles.shape[1] != 3:
            raise InputError(f"warp: vertices must be (V, 2) and triangles (F, 3), got {rest.shape} and "
                            f"{triangles.shape}")
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(rest)):
            raise InputError(f"warp: triangles index vertices outside 0..{len(rest) - 1}")
        self.image, self.rest, self.triangles = image, rest, triangles
        h, w = image.shape[:2]
        self._grid_y, self._grid_x = np.mgrid[:h, :w].astype(np.float32)

    def render(self, vertices: np.ndarray) -> np.ndarray:
        """The image warped so that the rest mesh lands on ``vertices`` (V, 2) px; same shape as the image."""
        vertices = np.asarray(vertices, np.float64)
        if vertices.shape != self.rest.shape or not np.isfinite(vertices).all():
            raise InputError(f"warp: displaced vertices must be finite and {self.rest.shape}, got "
                            f"{vertices.shape}")
        h, w = self.image.shape[:2]
        x0, y0 = np.maximum(np.floor(vertices.min(axis=0)).astype(int), 0)
        x1, y1 = np.minimum(np.ceil(vertices.max(axis=0)).astype(int) + 1, [w, h])
        out = self.image.copy()
        if x1 <= x0 or y1 <= y0:
            return out
        ids = triangle_labels(vertices, self.triangles, (x0, y0, x1 - 1, y1 - 1))
        maps = np.concatenate([inverse_affines(vertices, self.rest, self.triangles).reshape(-1, 6),
                               [[1, 0, 0, 0, 1, 0]]]).astype(np.float32)
        ids[ids < 0] = len(self.triangles)
        xs, ys = self._grid_x[y0:y1, x0:x1], self._grid_y[y0:y1, x0:x1]
        coef = [np.take(maps[:, k], ids) for k in range(6)]
        map_x = coef[0] * xs + coef[1] * ys + coef[2]
        map_y = coef[3] * xs + coef[4] * ys + coef[5]
        out[y0:y1, x0:x1] = cv2.remap(self.image, map_x, map_y, cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_REFLECT)
        return out
