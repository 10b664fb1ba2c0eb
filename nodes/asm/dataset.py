"""Annotated faces for training and evaluation: images with iBUG 68-point ``.pts`` files.

The split is fixed by name order: every fifth face (sorted by path relative
to the data folder) is held out for validation, so training and evaluation
agree on it without sharing state, and the model file records the names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.landmarks import read_pts

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


@dataclass(frozen=True)
class Face:
    """One annotated face: its name (path relative to the data folder) and files."""

    name: str
    image_path: Path
    points_path: Path

    def load(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) uint8 gray image and (68, 2) float64 landmarks, px."""
        gray = cv2.imread(str(self.image_path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise InputError(f"{self.image_path}: not a readable image")
        points = read_pts(self.points_path)
        if points.shape != (68, 2):
            raise InputError(f"{self.points_path}: {len(points)} points, expected the 68 iBUG landmarks")
        return gray, points


def find_faces(data: Path) -> list[Face]:
    """Every ``.pts`` under ``data`` that has an image beside it, sorted by name."""
    if not data.is_dir():
        raise InputError(f"face data folder {data} does not exist")
    faces = []
    for pts in sorted(data.rglob("*.pts")):
        image = next((pts.with_suffix(s) for s in IMAGE_SUFFIXES if pts.with_suffix(s).is_file()), None)
        if image is not None:
            faces.append(Face(pts.relative_to(data).with_suffix("").as_posix(), image, pts))
    if not faces:
        raise InputError(f"{data}: no images with iBUG .pts landmark files found")
    return faces


def split(faces: list[Face], every: int = 5) -> tuple[list[Face], list[Face]]:
    """(training, validation): every ``every``-th face is held out."""
    return ([f for i, f in enumerate(faces) if i % every],
            [f for i, f in enumerate(faces) if i % every == 0])


def mirror_face(gray: np.ndarray, points: np.ndarray, mirror: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The horizontally flipped image and its landmarks renumbered by ``mirror``."""
    flipped = np.ascontiguousarray(gray[:, ::-1])
    pts = points.copy()
    pts[:, 0] = gray.shape[1] - 1 - pts[:, 0]
    return flipped, pts[mirror]


def detection_matches(detection, points: np.ndarray) -> bool:
    """Whether a detection is of the annotated face: its centre within half a box of the landmarks' centre."""
    return bool(np.linalg.norm(detection.centre - points.mean(axis=0)) < 0.5 * detection.width)
