"""The default 2D cartoon target: a face drawn from a landmark shape, so its markup is exact.

The 68 iBUG landmarks are the shape model's mean face (``nodes/data/asm_ibug68.npz``)
made symmetric and upright, scaled onto the canvas, with the eyes enlarged
about their centres; every feature
is drawn through those points (skin inside the jaw line and a forehead arc,
brows, eyes with pupils, nose, lips), so the landmarks are where the drawing is.
"""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.asm.layout import ibug68
from nodeflow_capture.asm.model_file import ASMModel

SKIN, BLUSH, HAIR = (170, 200, 250), (150, 160, 245), (40, 50, 70)
INK, WHITE, IRIS, LIPS, MOUTH = (40, 40, 60), (250, 250, 250), (120, 80, 30), (80, 70, 200), (50, 40, 90)
RIGHT_EYE, LEFT_EYE = slice(36, 42), slice(42, 48)


def cartoon_landmarks(size: int = 512, eye_scale: tuple = (1.4, 2.4)) -> np.ndarray:
    """(68, 2) float64 landmarks of the cartoon on a ``size`` x ``size`` canvas, px."""
    mean = ASMModel.load().shape_model.mean
    mean = 0.5 * (mean + mean[ibug68().mirror] * [-1.0, 1.0])
    eyes = mean[45] - mean[36]
    angle = -np.arctan2(eyes[1], eyes[0])
    c, s = np.cos(angle), np.sin(angle)
    mean = mean @ np.array([[c, -s], [s, c]]).T
    span = mean.max(axis=0) - mean.min(axis=0)
    pts = (mean - mean.mean(axis=0)) * (0.55 * size / span[0]) + [size / 2, 0.56 * size]
    for eye in (RIGHT_EYE, LEFT_EYE):
        centre = pts[eye].mean(axis=0)
        pts[eye] = centre + (pts[eye] - centre) * np.asarray(eye_scale)
    return pts


def _poly(points: np.ndarray) -> np.ndarray:
    return np.round(points * 16).astype(np.int32)


def cartoon_face(size: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """The cartoon image (size, size, 3) uint8 BGR and its (68, 2) landmarks."""
    pts = cartoon_landmarks(size)
    img = np.full((size, size, 3), (235, 225, 215), np.uint8)
    jaw = pts[0:17]
    centre_x, brow_y = jaw[:, 0].mean(), pts[17:27, 1].min()
    half_width = (jaw[16, 0] - jaw[0, 0]) / 2
    arc = np.linspace(0, np.pi, 25)
    forehead = np.column_stack([centre_x + half_width * np.cos(arc),
                                np.minimum(jaw[0, 1], brow_y) - 0.15 * size * np.sin(arc)])
    outline = np.vstack([jaw, forehead[1:-1]])
    hair = np.vstack([forehead, forehead[::-1] - [0, 0.12 * size]])
    line = dict(lineType=cv2.LINE_AA, shift=4)
    cv2.fillPoly(img, [_poly(hair)], HAIR, **line)
    cv2.fillPoly(img, [_poly(outline)], SKIN, **line)
    cv2.polylines(img, [_poly(outline)], True, INK, 3, **line)
    for cheek in (pts[[2, 31]].mean(axis=0), pts[[14, 35]].mean(axis=0)):
        cv2.circle(img, tuple(_poly(cheek)), int(16 * size * 0.045), BLUSH, -1, **line)
    for brow in (pts[17:22], pts[22:27]):
        cv2.polylines(img, [_poly(brow)], False, HAIR, 7, **line)
    for eye in (RIGHT_EYE, LEFT_EYE):
        ball = np.full_like(img, WHITE)
        radius = 0.28 * float(np.ptp(pts[eye][:, 0]))
        centre = tuple(_poly(pts[eye].mean(axis=0)))
        cv2.circle(ball, centre, int(16 * radius), IRIS, -1, **line)
        cv2.circle(ball, centre, int(16 * radius * 0.45), INK, -1, **line)
        inside = cv2.fillPoly(np.zeros((size, size), np.uint8), [_poly(pts[eye])], 1, **line).astype(bool)
        img[inside] = ball[inside]
        cv2.polylines(img, [_poly(pts[eye])], True, INK, 3, **line)
    cv2.polylines(img, [_poly(pts[27:31])], False, INK, 2, **line)
    cv2.polylines(img, [_poly(pts[31:36])], False, INK, 3, **line)
    cv2.fillPoly(img, [_poly(pts[48:60])], LIPS, **line)
    cv2.fillPoly(img, [_poly(pts[60:68])], MOUTH, **line)
    cv2.polylines(img, [_poly(pts[48:60])], True, INK, 2, **line)
    return img, pts
