"""Packet types shared by the face-capture nodes: frames, meshes and array aliases.

Types that belong to one library are declared there: targets and rigs in
:mod:`nodeflow_capture.retarget.port_types`, calibrations in :mod:`nodeflow_capture.stereo.port_types`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import cv2
import numpy as np

from nodeflow.ports import Array, Value


class Frame:
    """One decoded video frame, shared by every node of its timestamp.

    The gray image and its gradients are computed once, on first use, and
    then shared: every node reading ``frame.gradients`` gets the same arrays.

    Attributes
    ----------
    index : int
        Frame number in the source (0-based).
    time_s : float
        Presentation time, seconds.
    bgr : ndarray, (H, W, 3) uint8
        The colour image as decoded (OpenCV channel order).
    fps : float
        Nominal frame rate of the source, frames/s.
    """

    __slots__ = ("__dict__", "bgr", "fps", "index", "time_s")

    def __init__(self, index: int, time_s: float, bgr: np.ndarray, fps: float = 30.0):
        if bgr.ndim == 2:
            bgr = cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
        self.index = int(index)
        self.time_s = float(time_s)
        self.bgr = bgr
        self.fps = float(fps)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) in pixels."""
        return self.bgr.shape[:2]

    @cached_property
    def gray_u8(self) -> np.ndarray:
        """(H, W) uint8 luminance (for OpenCV's LK and template matching)."""
        return cv2.cvtColor(self.bgr, cv2.COLOR_BGR2GRAY)

    @cached_property
    def gray(self) -> np.ndarray:
        """(H, W) float32 luminance in gray levels 0..255."""
        return self.gray_u8.astype(np.float32)

    @cached_property
    def gradients(self) -> tuple[np.ndarray, np.ndarray]:
        """(gx, gy), each (H, W) float32: central-difference-like Scharr derivatives, gray levels/px."""
        gx = cv2.Scharr(self.gray, cv2.CV_32F, 1, 0, scale=1.0 / 32.0)
        gy = cv2.Scharr(self.gray, cv2.CV_32F, 0, 1, scale=1.0 / 32.0)
        return gx, gy

    def shared(self, key: object, compute: Callable[[], Any]) -> Any:
        """A value derived from this frame, computed on first request and shared afterwards.

        Nodes use it for per-frame work others may reuse (an LK pyramid).
        """
        store = self.__dict__.setdefault("_shared", {})
        if key not in store:
            store[key] = compute()
        return store[key]

    def __getstate__(self) -> dict:
        return {"index": self.index, "time_s": self.time_s, "bgr": self.bgr, "fps": self.fps}

    def __setstate__(self, state: dict) -> None:
        self.index, self.time_s, self.bgr = state["index"], state["time_s"], state["bgr"]
        self.fps = state["fps"]

    def __repr__(self) -> str:
        h, w = self.shape
        return f"Frame(index={self.index}, time_s={self.time_s:.3f}, {w}x{h})"


def frames(images: Iterable[np.ndarray], fps: float = 30.0) -> Iterator[Frame]:
    """Frames from images: a (T, H, W, 3) BGR uint8 array, a (T, H, W) gray one, or any iterable of them.

    For :func:`nodeflow.run`'s ``sources``: ``sources={"src": frames(video)}``;
    frame ``i`` is at ``i / fps`` seconds.
    """
    for index, image in enumerate(images):
        image = np.asarray(image)
        if image.dtype != np.uint8 or image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
            raise ValueError(f"frame {index}: expected an (H, W, 3) BGR or (H, W) gray uint8 image, got "
                             f"{image.dtype} {image.shape}")
        yield Frame(index, index / fps, np.ascontiguousarray(image), fps)


@dataclass(eq=False)
class Mesh:
    """A 2D triangle mesh over the face, built on a reference frame.

    Attributes
    ----------
    vertices : ndarray, (V, 2) float32
        Vertex positions in the reference frame, px.
    triangles : ndarray, (F, 3) int32
        Vertex indices, counter-clockwise in image coordinates (y down).
    feature_index : ndarray, (H,) int64
        The vertex of each feature point, in markup order.
    seam_index : ndarray, (B,) int64
        Vertices Triangle added on the outline or hole polygons; each lies on
        the segment between feature points ``seam_ends[b]`` (indices into the
        feature points) at parameter ``seam_t[b]`` in [0, 1].
    seam_ends : ndarray, (B, 2) int64
    seam_t : ndarray, (B,) float64
    """

    vertices: np.ndarray
    triangles: np.ndarray
    feature_index: np.ndarray
    seam_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    seam_ends: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    seam_t: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def boundary_positions(self, features: np.ndarray) -> np.ndarray:
        """(B, 2) positions of the seam vertices that follow the given (H, 2) feature points."""
        f = np.asarray(features, np.float64)
        t = self.seam_t[:, None]
        return (1 - t) * f[self.seam_ends[:, 0]] + t * f[self.seam_ends[:, 1]]

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) int64 unique undirected edges, smaller index first."""
        t = self.triangles
        e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
        return np.unique(np.sort(e, axis=1), axis=0).astype(np.int64)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)


FRAME = Value(Frame)
MESH = Value(Mesh)
POINTS = Array(("N", 2), "float32")
VERTICES = Array(("V", 2), "float32")
CONFIDENCE = Array(("N",), "float32")
VERTICES3D = Array(("V", 3), "float32")
IMAGE = Array(("H", "W", 3), "uint8")
