"""Pixel–triangle tables and bilinear sampling for photometric mesh tracking.

A pixel table lists every pixel centre covered by a mesh, the triangle it
falls in and its barycentric coordinates; with it, the warped position of
every pixel under new vertex positions is one matrix product, and one
vectorised gather samples the next image there (SPEC §2.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
from nodeflow_capture.geometry import cross2


@dataclass
class PixelTable:
    """Covered pixels of a mesh, sorted by triangle.

    Attributes
    ----------
    xy : ndarray, (N, 2) float64
        Pixel centres, px.
    triangle : ndarray, (N,) int64
        Triangle of each pixel (non-decreasing).
    bary : ndarray, (N, 3) float64
        Barycentric coordinates of each pixel in its triangle.
    counts : ndarray, (F,) int64
        Pixels per triangle (0 for a triangle that covers no pixel centre).
    interpolation : scipy.sparse.csc_matrix, (N, V)
        Barycentric weights: ``interpolation @ vertices`` warps the pixels. Compressed by
        column: scipy's product is a quarter faster that way than by row, with the same sums in
        the same order (each row's entries in increasing column order either way).
    """

    xy: np.ndarray
    triangle: np.ndarray
    bary: np.ndarray
    counts: np.ndarray
    interpolation: sp.csc_matrix

    def warp(self, vertices: np.ndarray) -> np.ndarray:
        """(N, 2) positions of the pixels under new (V, 2) vertex positions, px."""
        return self.interpolation @ np.asarray(vertices, np.float64)

    def subset(self, keep: np.ndarray) -> PixelTable:
        """The table restricted to the pixels where ``keep`` (N,) is true."""
        tri = self.triangle[keep]
        return PixelTable(self.xy[keep], tri, self.bary[keep], np.bincount(tri, minlength=len(self.counts)),
                          self.interpolation[np.flatnonzero(keep)])


def barycentric(xy: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(N, 3) barycentric coordinates of (N, 2) points in (N, 3, 2) triangles."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    area = cross2(b - a, c - a)
    area = np.where(np.abs(area) > 1e-12, area, 1e-12)
    l1 = cross2(xy - a, c - a) / area
    l2 = cross2(b - a, xy - a) / area
    return np.stack([1 - l1 - l2, l1, l2], axis=1)


def pixel_table(vertices: np.ndarray, triangles: np.ndarray, shape: tuple[int, int],
                step: int = 1) -> PixelTable:
    """The pixel table of a mesh over an image of ``shape`` (H, W).

    Pixel centres inside the image and inside a triangle are kept (found with
    matplotlib's trapezoid-map triangle finder, vectorised over pixels);
    ``step`` > 1 keeps every ``step``-th pixel in x and y.
    """
    v = np.asarray(vertices, np.float64)
    h, w = shape
    x0, y0 = np.floor(np.maximum(v.min(axis=0), 0)).astype(int)
    x1, y1 = np.ceil(np.minimum(v.max(axis=0), [w - 1, h - 1])).astype(int)
    gy, gx = np.mgrid[y0 : y1 + 1 : step, x0 : x1 + 1 : step]
    gx, gy = gx.ravel().astype(np.float64), gy.ravel().astype(np.float64)
    from matplotlib.tri import Triangulation  # imported here: capture nodes load without matplotlib

    try:
        tri = Triangulation(v[:, 0], v[:, 1], triangles).get_trifinder()(gx, gy)
    except RuntimeError:
        tri = triangle_labels(v, triangles, (x0, y0, x1, y1))[::step, ::step].ravel()
    keep = tri >= 0
    xy = np.c_[gx[keep], gy[keep]]
    tri = tri[keep].astype(np.int64)
    order = np.argsort(tri, kind="stable")
    xy, tri = xy[order], tri[order]
    bary = barycentric(xy, v[triangles[tri]])
    counts = np.bincount(tri, minlength=len(triangles))
    rows = np.repeat(np.arange(len(xy)), 3)
    interpolation = sp.csc_matrix((bary.ravel(), (rows, triangles[tri].ravel())),
                                  shape=(len(xy), len(v)))
    return PixelTable(xy, tri, bary, counts, interpolation)


def triangle_labels(vertices: np.ndarray, triangles: np.ndarray, box: tuple[int, int, int, int],
                    order: np.ndarray | None = None) -> np.ndarray:
    """(y1 − y0 + 1, x1 − x0 + 1) int32 triangle index per pixel of ``box`` (x0, y0, x1, y1 inclusive).

    Triangles are drawn in ``order`` (default: index order; a triangle left
    out is not drawn), later ones over earlier ones (``cv2.fillConvexPoly``,
    1/16 px vertex precision); −1 where none is.
    """
    x0, y0, x1, y1 = box
    labels = np.full((y1 - y0 + 1, x1 - x0 + 1), -1, np.int32)
    shift = 4
    corners = np.asarray(vertices, np.float64)[triangles] - [x0, y0]
    corners = np.rint(corners * (1 << shift)).astype(np.int32)
    for index in range(len(triangles)) if order is None else order:
        cv2.fillConvexPoly(labels, corners[index], int(index), lineType=cv2.LINE_8, shift=shift)
    return labels


def sample_bilinear(image: np.ndarray, xy: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
    """Bilinear samples of an (H, W, C) float32 image at (N, 2) positions → (N, C) float32.

    ``origin`` (2,): the position of the image's pixel [0, 0] in the frame of
    ``xy`` (an image region's corner), subtracted as the maps are written.
    Positions outside the image take the nearest border value. OpenCV
    interpolates float32 images in floating point (checked against an exact
    bilinear formula in the tests); the maps are laid out 1024 wide because
    ``cv2.remap`` takes at most 32767 rows.
    """
    n = len(xy)
    width = 1024
    rows = -(-n // width)
    maps = np.empty((2, rows * width), np.float32)
    for axis, shift in enumerate((0.0, 0.0) if origin is None else origin):
        np.subtract(xy[:, axis], shift, out=maps[axis, :n], casting="same_kind")  # a coordinate at a time
    maps[:, n:] = 0.0
    out = cv2.remap(image, maps[0].reshape(rows, width), maps[1].reshape(rows, width), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(rows * width, -1)[:n]
