"""The iBUG 68-point markup's structure: contours, groups, mirror map (``ibug68.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import yaml

LAYOUT_FILE = Path(__file__).parent / "ibug68.yaml"


@dataclass(frozen=True)
class Layout:
    """Structure of a landmark markup.

    Attributes
    ----------
    size : int
        Number of landmarks N.
    contours : dict of str to (tuple of int, bool)
        Chains of landmarks and whether each is closed.
    groups : dict of str to (int, int)
        First and last landmark of each evaluation group.
    mirror : (N,) int ndarray
        ``mirror[i]`` is the landmark that i becomes in the flipped image.
    normalise_by : (int, int)
        The two landmarks whose distance normalises errors (outer eye corners).
    prev, next : (N,) int ndarray
        Neighbours of each landmark along its contour (itself at an open end).
    """

    size: int
    contours: dict
    groups: dict
    mirror: np.ndarray
    normalise_by: tuple
    prev: np.ndarray
    next: np.ndarray

    def normals(self, shape: np.ndarray) -> np.ndarray:
        """(..., N, 2) unit normals of a shape (..., N, 2): perpendicular to the contour tangent."""
        tangent = shape[..., self.next, :] - shape[..., self.prev, :]
        normal = np.stack([-tangent[..., 1], tangent[..., 0]], axis=-1)
        return normal / np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-9)

    def group_slices(self) -> dict[str, slice]:
        return {name: slice(a, b + 1) for name, (a, b) in self.groups.items()}


@cache
def ibug68() -> Layout:
    """The iBUG 68 layout from ``ibug68.yaml``."""
    doc = yaml.safe_load(LAYOUT_FILE.read_text())
    n = int(doc["points"])
    prev, nxt = np.arange(n), np.arange(n)
    contours = {}
    for name, c in doc["contours"].items():
        pts, closed = [int(i) for i in c["points"]], bool(c["closed"])
        contours[name] = (tuple(pts), closed)
        for k, i in enumerate(pts):
            prev[i] = pts[k - 1] if (k > 0 or closed) else i
            nxt[i] = pts[(k + 1) % len(pts)] if (k < len(pts) - 1 or closed) else i
    mirror = np.asarray(doc["mirror"], np.intp)
    if sorted(mirror.tolist()) != list(range(n)) or not np.array_equal(mirror[mirror], np.arange(n)):
        raise ValueError(f"{LAYOUT_FILE}: 'mirror' must be an involutive permutation of 0..{n - 1}")
    groups = {g: (int(a), int(b)) for g, (a, b) in doc["groups"].items()}
    return Layout(n, contours, groups, mirror, tuple(doc["normalise_by"]), prev, nxt)
