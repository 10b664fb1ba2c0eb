"""A software renderer of textured triangle meshes through a pinhole camera, exact to the pixel.

Used by SyntheticStereo, whose ground truth must agree with its pictures:
vertices in the camera frame (mm, x right, y down, z forward) are projected
by K; the front-facing triangles are drawn far to near into a triangle-id
image (:func:`nodeflow_capture.capture.raster.triangle_labels`); each covered pixel
gets perspective-correct barycentric coordinates in its triangle, hence
texture coordinates, and one bilinear ``cv2.remap`` of the texture colours
it. Pixels that no triangle covers show the background.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from nodeflow_capture.capture.raster import barycentric, triangle_labels
from nodeflow_capture.errors import InputError
from nodeflow_capture.geometry import project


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
        raise InputError("render: a vertex is at or behind the camera")
    w, h = size
    px = project(k, v)
    corners3d = v[triangles]
    normals = np.cross(corners3d[:, 1] - corners3d[:, 0], corners3d[:, 2] - corners3d[:, 0])
    front = np.einsum("fd,fd->f", normals, corners3d.mean(axis=1)) < 0
    order = np.flatnonzero(front)
    order = order[np.argsort(-corners3d[order, :, 2].mean(axis=1))]
    ids = triangle_labels(px, triangles, (0, 0, w - 1, h - 1), order)
    pixels = np.flatnonzero(ids.ravel() >= 0)
    tri = ids.ravel()[pixels]
    xy = np.column_stack([pixels % w, pixels // w]).astype(np.float64)
    screen = barycentric(xy, px[triangles[tri]])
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
