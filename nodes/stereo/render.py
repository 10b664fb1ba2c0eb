"""A software renderer of textured triangle meshes through a pinhole camera, exact to the pixel.

Used by SyntheticStereo, whose ground truth must agree with its pictures:
vertices in the camera frame (mm, x right, y down, z forward) are projected
by K; the front-facing triangles are drawn far to near into a triangle-id
image (``cv2.fillConvexPoly``, 1/16 px vertex precision); each covered pixel
gets perspective-correct barycentric coordinates in its triangle, hence
texture coordinates, and one bilinear ``cv2.remap`` of the texture colours
it. Pixels that no triangle covers show the background.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from nodeflow.errors import UserError


def project(k: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 2) pixels of camera-frame points (n, 3) (OpenCV convention: integer = pixel centre)."""
    p = np.asarray(points, np.float64)
    return p[:, :2] / p[:, 2:3] @ k[:2, :2].T + k[:2, 2]


def screen_barycentric(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(n, 3) screen-space barycentric coordinates of pixels (n, 2) in triangles (n, 3, 2)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    den = np.where(np.abs(den) > 1e-12, den, 1e-12)
    u = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    v = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    return np.column_stack([1 - u - v, u, v])


def perspective_weights(screen: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """Perspective-correct barycentric weights from screen-space ones (n, 3) and corner depths (n, 3)."""
    w = screen / depths
    return w / np.sum(w, axis=1, keepdims=True)


@dataclass(frozen=True)
class Fragments:
    """Which surface point every pixel sees.

    Attributes
    ----------
    triangle : (H, W) int32 — triangle index, −1 for background
    weights : (P, 3) float64 — perspective-correct barycentric weights of the covered pixels
    pixels : (P,) int64 — flat indices of the covered pixels
    """

    triangle: np.ndarray
    weights: np.ndarray
    pixels: np.ndarray


def rasterise(k: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, size: tuple[int, int]) -> Fragments:
    """The visible triangle and barycentric weights at every pixel of a (width, height) image."""
    v = np.asarray(vertices, np.float64)
    if (v[:, 2] <= 1e-6).any():
        raise UserError("render: a vertex is at or behind the camera")
    w, h = size
    px = project(k, v)
    corners3d = v[triangles]
    normals = np.cross(corners3d[:, 1] - corners3d[:, 0], corners3d[:, 2] - corners3d[:, 0])
    front = np.einsum("fd,fd->f", normals, corners3d.mean(axis=1)) < 0
    order = np.flatnonzero(front)
    order = order[np.argsort(-corners3d[order, :, 2].mean(axis=1))]
    ids = np.full((h, w), -1, np.int32)
    fixed = np.round(px[triangles] * 16).astype(np.int32)
    for f in order:
        cv2.fillConvexPoly(ids, fixed[f], int(f), lineType=cv2.LINE_8, shift=4)
    pixels = np.flatnonzero(ids.ravel() >= 0)
    tri = ids.ravel()[pixels]
    xy = np.column_stack([pixels % w, pixels // w]).astype(np.float64)
    screen = screen_barycentric(xy, px[triangles[tri]])
    weights = perspective_weights(screen, v[triangles[tri], 2])
    return Fragments(ids, weights, pixels)


def shade(
    fragments: Fragments, triangles: np.ndarray, uv: np.ndarray, texture: np.ndarray, background: np.ndarray
) -> np.ndarray:
    """(H, W, 3) float32: the texture at each covered pixel's texture coordinates, else the background."""
    h, w = fragments.triangle.shape
    tri = fragments.triangle.ravel()[fragments.pixels]
    coords = np.einsum("pb,pbd->pd", fragments.weights, uv[triangles[tri]]).astype(np.float32)
    map_x = np.full(h * w, -1.0, np.float32)
    map_y = np.full(h * w, -1.0, np.float32)
    map_x[fragments.pixels], map_y[fragments.pixels] = coords[:, 0], coords[:, 1]
    colours = cv2.remap(
        texture, map_x.reshape(h, w), map_y.reshape(h, w), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
    )
    out = background.astype(np.float32).copy()
    covered = fragments.triangle >= 0
    out[covered] = colours[covered]
    return out
