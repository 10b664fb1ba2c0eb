"""The default 3D target: a stylised face (the front of a head) generated with exact landmarks.

The 68 iBUG landmarks are the cartoon's (:func:`nodeflow_capture.retarget.cartoon.cartoon_landmarks`,
the shape model's mean face made symmetric and upright, eyes a little enlarged)
in millimetres, y up. Shewchuk's Triangle meshes the face region (the jaw
line closed by a forehead arc) with the 68 landmarks as its first 68
vertices, so the landmark-to-vertex map is the identity; the depth is a
smooth height field — an ellipsoid with a nose, brow ridge, eye sockets,
cheekbones, lips and chin — so every landmark sits exactly on the surface.
Vertex colours paint skin, lips, eyes and brows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import triangle
from matplotlib.path import Path as PolygonPath
from nodeflow_capture.retarget.cartoon import cartoon_landmarks

SKIN, LIPS, WHITE, IRIS, PUPIL, BROW, BLUSH = ((236, 196, 170), (196, 84, 92), (248, 248, 248),
                                             (60, 110, 150), (25, 25, 35), (70, 50, 40), (240, 160, 160))


@dataclass(frozen=True)
class Bump:
    """An anisotropic Gaussian bump of the height field: centre (mm), widths (mm), height (mm)."""

    centre: tuple[float, float]
    width: tuple[float, float]
    height: float

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        u = (xy - np.asarray(self.centre)) / np.asarray(self.width)
        return self.height * np.exp(-0.5 * np.sum(u**2, axis=1))


def landmarks_mm(face_width_mm: float = 140.0) -> np.ndarray:
    """(68, 2) landmarks in mm, x right, y up, the nose tip at the origin."""
    pts = cartoon_landmarks(512, eye_scale=(1.2, 1.7))
    pts = (pts - pts[30]) * (face_width_mm / float(np.ptp(pts[0:17, 0])))
    return pts * [1.0, -1.0]


def face_outline(landmarks: np.ndarray, arc_points: int = 21) -> np.ndarray:
    """(17 + arc_points − 2, 2) polygon: the jaw (landmarks 0–16) closed by a forehead arc."""
    jaw = landmarks[0:17]
    centre_x = jaw[:, 0].mean()
    half_width = (jaw[16, 0] - jaw[0, 0]) / 2
    top = max(jaw[0, 1], jaw[16, 1])
    brow_top = landmarks[17:27, 1].max()
    angles = np.linspace(0.0, np.pi, arc_points)[1:-1]
    height = brow_top - top + 0.45 * half_width
    arc = np.column_stack([centre_x + half_width * np.cos(angles), top + height * np.sin(angles)])
    return np.vstack([jaw, arc])


def height_field(xy: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
    """(n,) depth z (mm, toward the viewer) of points (n, 2) of the face."""
    jaw = landmarks[0:17]
    a = 0.62 * float(np.ptp(jaw[:, 0]))
    centre_y = 0.5 * (landmarks[8, 1] + landmarks[17:27, 1].max()) + 8.0
    b = 0.95 * float(landmarks[17:27, 1].max() - landmarks[8, 1])
    depth = 0.75 * a
    r2 = (xy[:, 0] / a) ** 2 + ((xy[:, 1] - centre_y) / b) ** 2
    z = depth * np.sqrt(np.clip(1.0 - r2, 0.02, None)) - depth
    eyes = [landmarks[36:42].mean(axis=0), landmarks[42:48].mean(axis=0)]
    bridge = 0.5 * (landmarks[27] + landmarks[30])
    bumps = [
        Bump(tuple(bridge), (5.0, 0.6 * float(landmarks[27, 1] - landmarks[30, 1])), 9.0),
        Bump(tuple(landmarks[30] + [0.0, 3.0]), (7.0, 7.0), 14.0),
        Bump(tuple(landmarks[31]), (5.0, 4.0), 5.0), Bump(tuple(landmarks[35]), (5.0, 4.0), 5.0),
        Bump(tuple(landmarks[19] - [0.0, 2.0]), (16.0, 5.0), 4.0),
        Bump(tuple(landmarks[24] - [0.0, 2.0]), (16.0, 5.0), 4.0),
        *(Bump(tuple(e), (11.0, 8.0), -6.0) for e in eyes),
        *(Bump(tuple(e + [s * 12.0, -22.0]), (14.0, 10.0), 4.0) for e, s in zip(eyes, (-1, 1), strict=True)),
        Bump(tuple(landmarks[[51, 57]].mean(axis=0)), (18.0, 8.0), 5.0),
        Bump(tuple(landmarks[8] + [0.0, 10.0]), (12.0, 9.0), 4.0),
    ]
    return z + sum(bump(xy) for bump in bumps)


def polyline_distance(xy: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(n,) distance of points (n, 2) to an open polyline (k, 2)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("nkd,kd->nk", xy[:, None] - a[None], ab) / np.sum(ab**2, axis=1)
    nearest = a[None] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[None]
    return np.min(np.linalg.norm(xy[:, None] - nearest, axis=2), axis=1)


def vertex_colours(xy: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 RGB colour of each vertex (skin, blush, brows, lips, eyes)."""
    colours = np.tile(np.asarray(SKIN, np.float64), (len(xy), 1))
    for cheek in (landmarks[[2, 31]].mean(axis=0), landmarks[[14, 35]].mean(axis=0)):
        w = np.exp(-0.5 * np.sum((xy - cheek) ** 2, axis=1) / 9.0**2)[:, None]
        colours = (1 - 0.6 * w) * colours + 0.6 * w * np.asarray(BLUSH)
    for brow in (landmarks[17:22], landmarks[22:27]):
        colours[polyline_distance(xy, brow) < 2.5] = BROW
    colours[PolygonPath(landmarks[48:60]).contains_points(xy)] = LIPS
    for eye in (landmarks[36:42], landmarks[42:48]):
        inside = PolygonPath(eye).contains_points(xy, radius=0.5)
        radius = np.linalg.norm(xy - eye.mean(axis=0), axis=1)
        size = 0.22 * float(np.ptp(eye[:, 0]))
        colours[inside] = WHITE
        colours[inside & (radius < size)] = IRIS
        colours[inside & (radius < 0.45 * size)] = PUPIL
    return np.rint(colours).astype(np.uint8)


def stylised_head(vertices: int = 5000, margin_mm: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                        np.ndarray]:
    """The default 3D target.

    Parameters
    ----------
    vertices : int
        About how many vertices.
    margin_mm : float
        How far the surface reaches beyond the jaw line and forehead arc (0: the
        jaw landmarks are on the border; a synthetic camera wants a margin, as a
        real face goes on beyond its jaw line).

    Returns
    -------
    vertices : (N, 3) float64, mm (x right, y up, z toward the viewer)
    triangles : (F, 3) int64, counter-clockwise seen from +z
    landmark_vertex : (68,) int64, the vertex of each iBUG landmark (0..67)
    colours : (N, 3) uint8 RGB
    """
    marks = landmarks_mm()
    outline = face_outline(marks)
    if margin_mm > 0:
        centre = outline.mean(axis=0)
        radial = outline - centre
        border = outline + margin_mm * radial / np.linalg.norm(radial, axis=1, keepdims=True)
        points = np.vstack([marks, outline[17:], border])
        ring = np.arange(68 + len(outline) - 17, len(points))
    else:
        border = outline
        points = np.vstack([marks, outline[17:]])
        ring = np.r_[np.arange(17), np.arange(68, len(points))]
    segments = np.column_stack([ring, np.roll(ring, -1)])
    x, y = border[:, 0], border[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    mesh = triangle.triangulate({"vertices": points, "segments": segments},
                                f"pq28a{area / (1.3 * vertices):.6f}Q")
    xy = mesh["vertices"]
    if not np.allclose(xy[:68], marks):
        raise RuntimeError("Triangle moved a landmark vertex")
    xyz = np.column_stack([xy, height_field(xy, marks)])
    tris = mesh["triangles"].astype(np.int64)
    return xyz, tris, np.arange(68, dtype=np.int64), vertex_colours(xy, marks)
