"""Face photos with their landmarks: the shipped astronaut or a user's image, placed in a frame."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from nodeflow_capture.errors import InputError
from nodeflow_capture.io.landmarks import read_landmarks

DATA = Path(__file__).parent / "data"
ASTRONAUT_LANDMARKS = DATA / "astronaut_68.json"
ASTRONAUT = DATA / "astronaut.png"
COFFEE = DATA / "coffee.png"


def shipped_image(path: Path) -> np.ndarray:
    """A sample photo shipped in ``nodes/data`` (see its README for the licences), BGR uint8."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"the shipped image {path} is missing or unreadable (a broken install?)")
    return image


def load_face(image: str, landmarks: str | None) -> tuple[np.ndarray, np.ndarray]:
    """The source photo (H, W, 3) uint8 BGR and its (68, 2) iBUG landmarks."""
    if image == "astronaut":
        bgr = shipped_image(ASTRONAUT)
        points = landmarks or str(ASTRONAUT_LANDMARKS)
        return bgr, (np.asarray(json.loads(Path(points).read_text())["points"])
                     if landmarks is None else read_landmarks(points))
    bgr = cv2.imread(image, cv2.IMREAD_COLOR)
    if bgr is None:
        raise InputError(f"cannot read image {image}")
    if landmarks is None:
        guess = Path(image).with_suffix(".pts")
        if not guess.is_file():
            raise InputError(f"no landmarks for {image}: give params.landmarks (.pts/.json/.csv)")
        landmarks = str(guess)
    points = read_landmarks(landmarks)
    if len(points) != 68:
        raise InputError(f"{landmarks}: expected 68 iBUG landmarks, got {len(points)}")
    return bgr, points


def place_face(bgr: np.ndarray, landmarks: np.ndarray, width: int, height: int,
               face_height: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale and shift the photo onto the canvas; returns (canvas float32 BGR, landmarks)."""
    lm = np.asarray(landmarks, np.float64)
    current = lm[8, 1] - lm[17:27, 1].mean()
    if current <= 1:
        raise InputError("landmarks do not look like a face (chin above the brows)")
    s = face_height / current
    centre = (lm.min(0) + lm.max(0)) / 2
    shift = np.array([width / 2, height / 2]) - s * centre
    m = np.array([[s, 0, shift[0]], [0, s, shift[1]]])
    canvas = cv2.warpAffine(bgr.astype(np.float32), m, (width, height), flags=cv2.INTER_CUBIC,
                            borderMode=cv2.BORDER_REFLECT)
    return canvas, lm * s + shift
