"""Finding the left view's mesh vertices in the right view, along their epipolar lines, to sub-pixel.

Both first frames are rectified (``cv2.stereoRectify``: epipolar lines become
image rows), so each vertex is searched along one row. Per vertex:

1. **search**: zero-mean normalised cross-correlation (ZNCC: blind to each
   view's gain and offset) of a window around the vertex against every
   disparity in the rig's range, the window masked to the face — pixels of
   the left window outside the face mesh do not count, so a vertex on the
   grazing face border is not pulled by the background behind it at another
   disparity;
2. **consistency**: a vertex whose disparity differs from the median of its
   mesh neighbours by more than ``max_jump`` px is searched again near that
   median (repeated, so isolated false matches are replaced);
3. **refinement**: Gauss–Newton on the masked window with a per-vertex gain
   and offset, bilinear sampling, to a fraction of a pixel.

The matched points are mapped back from the rectified right image to the
right camera's own pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from nodeflow_capture.capture.raster import sample_bilinear, triangle_labels
from nodeflow_capture.stereo.calibration import StereoCalibration


@dataclass(frozen=True)
class MatchResult:
    """Right-view positions of the left-view points and how sure each match is.

    Attributes
    ----------
    points : (n, 2) float64 — right-view pixels
    disparity : (n,) float64 — rectified disparity, px
    score : (n,) float64 — ZNCC at the refined match, −1..1
    """

    points: np.ndarray
    disparity: np.ndarray
    score: np.ndarray


class Rectifier:
    """Rectification maps of a rig and the point transforms between raw and rectified pixels."""

    def __init__(self, calibration: StereoCalibration):
        self.calibration = calibration
        rect = calibration.rectification()
        self.r1, self.r2, self.p1, self.p2 = rect["R1"], rect["R2"], rect["P1"], rect["P2"]
        size = calibration.image_size
        self.maps = [
            cv2.initUndistortRectifyMap(k, d, r, p, size, cv2.CV_32FC1)
            for k, d, r, p in (
                (calibration.K1, calibration.D1, self.r1, self.p1),
                (calibration.K2, calibration.D2, self.r2, self.p2),
            )
        ]

    def image(self, gray: np.ndarray, view: int) -> np.ndarray:
        map_x, map_y = self.maps[view]
        return cv2.remap(gray, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    def to_rectified(self, points: np.ndarray, view: int) -> np.ndarray:
        c = self.calibration
        k, d, r, p = (c.K1, c.D1, self.r1, self.p1) if view == 0 else (c.K2, c.D2, self.r2, self.p2)
        return cv2.undistortPoints(np.asarray(points, np.float64).reshape(-1, 1, 2), k, d, R=r, P=p).reshape(
            -1, 2
        )

    def from_rectified(self, points: np.ndarray, view: int) -> np.ndarray:
        c = self.calibration
        k, d, r, p = (c.K1, c.D1, self.r1, self.p1) if view == 0 else (c.K2, c.D2, self.r2, self.p2)
        pts = np.asarray(points, np.float64)
        rays = np.column_stack([(pts - p[:2, 2]) / np.diag(p)[:2], np.ones(len(pts))]) @ r
        projected, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), k, d)
        return projected.reshape(-1, 2)


def _bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of a (H, W) float32 image at positions x, y (any equal shapes); that shape."""
    return sample_bilinear(image, np.column_stack([x.ravel(), y.ravel()]))[:, 0].reshape(x.shape)


def _masked_zncc(template: np.ndarray, windows: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(..., k) ZNCC of templates (..., h, w) with windows (..., k, h, w) over mask weights (..., h, w)."""
    m = mask / np.maximum(mask.sum(axis=(-2, -1), keepdims=True), 1e-9)
    t = template - np.sum(template * m, axis=(-2, -1), keepdims=True)
    tn = np.sqrt(np.sum(t * t * m, axis=(-2, -1)))[..., None]
    m, t = m[..., None, :, :], t[..., None, :, :]
    w = windows - np.sum(windows * m, axis=(-2, -1), keepdims=True)
    wn = np.sqrt(np.sum(w * w * m, axis=(-2, -1)))
    return np.sum(w * t * m, axis=(-2, -1)) / np.maximum(tn * wn, 1e-9)


def match_points(
    left_gray: np.ndarray,
    right_gray: np.ndarray,
    points: np.ndarray,
    triangles: np.ndarray,
    calibration: StereoCalibration,
    depth_range: tuple[float, float] = (300.0, 2000.0),
    half: int = 6,
    max_jump: float = 2.0,
    iterations: int = 8,
) -> MatchResult:
    """Right-view matches of left-view ``points`` (n, 2) of a mesh with ``triangles`` (the face mask)."""
    rect = Rectifier(calibration)
    left = rect.image(left_gray.astype(np.float32), 0)
    right = rect.image(right_gray.astype(np.float32), 1)
    pts = rect.to_rectified(points, 0)
    h, w = left.shape
    face = (triangle_labels(pts, triangles, (0, 0, w - 1, h - 1)) >= 0).astype(np.float32)
    focal_baseline = abs(rect.p2[0, 3])
    d_lo, d_hi = focal_baseline / depth_range[1], focal_baseline / depth_range[0]
    offsets = np.arange(-half, half + 1, dtype=np.float64)
    gy, gx = np.meshgrid(offsets, offsets, indexing="ij")
    disparity = np.zeros(len(pts))
    score = np.full(len(pts), -1.0)
    xs, ys = pts[:, 0, None, None] + gx[None], pts[:, 1, None, None] + gy[None]
    templates = _bilinear(left, xs, ys)
    masks = np.maximum(_bilinear(face, xs, ys), 0.0)
    candidates = np.arange(np.floor(d_lo), np.ceil(d_hi) + 1)

    def search(i: int, values: np.ndarray) -> tuple[float, float]:
        x, y = pts[i]
        xs = (x - values)[:, None, None] + gx[None]
        windows = _bilinear(right, xs, np.broadcast_to(y + gy[None], xs.shape))
        scores = _masked_zncc(templates[i], windows, masks[i])
        best = int(np.argmax(scores))
        return float(values[best]), float(scores[best])

    for i in range(len(pts)):
        disparity[i], score[i] = search(i, candidates)
    neighbours = _neighbours(triangles, len(pts))
    for _ in range(3):
        medians = np.array(
            [np.median(disparity[n]) if len(n) else disparity[i] for i, n in enumerate(neighbours)]
        )
        bad = np.flatnonzero(np.abs(disparity - medians) > max_jump)
        if not len(bad):
            break
        for i in bad:
            disparity[i], score[i] = search(i, medians[i] + np.arange(-3.0, 3.5, 0.5))
    disparity, score = _refine(right, pts, disparity, templates, masks, gx, gy, iterations)
    matched = np.column_stack([pts[:, 0] - disparity, pts[:, 1]])
    return MatchResult(rect.from_rectified(matched, 1), disparity, score)


def _neighbours(triangles: np.ndarray, n: int) -> list[np.ndarray]:
    pairs = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    out: list[list[int]] = [[] for _ in range(n)]
    for a, b in pairs:
        out[a].append(b)
        out[b].append(a)
    return [np.asarray(v, np.int64) for v in out]


def _refine(
    right: np.ndarray,
    pts: np.ndarray,
    disparity: np.ndarray,
    templates: np.ndarray,
    masks: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    iterations: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Newton per point, all points together; returns the disparity at the point and the ZNCC.

    Unknowns per point: the disparity, its slope across the window in x and y
    (a slanted surface: the face's sides), and the right view's gain and offset.
    """
    t = templates.astype(np.float64)
    m = masks.astype(np.float64)
    n = len(pts)
    params = np.zeros((n, 5))
    params[:, 0], params[:, 3] = disparity, 1.0
    grad_x = cv2.Sobel(right, cv2.CV_32F, 1, 0, ksize=1, scale=0.5)
    ys = np.broadcast_to(pts[:, 1, None, None] + gy[None], t.shape)

    def sample(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        shift = p[:, 0, None, None] + p[:, 1, None, None] * gx[None] + p[:, 2, None, None] * gy[None]
        xs = pts[:, 0, None, None] + gx[None] - shift
        return _bilinear(right, xs, ys).astype(np.float64), -_bilinear(grad_x, xs, ys).astype(np.float64)

    for _ in range(iterations):
        values, slope = sample(params)
        gain, offset = params[:, 3, None, None], params[:, 4, None, None]
        residual = gain * values + offset - t
        g = gain * slope
        jac = np.stack([g, g * gx[None], g * gy[None], values, np.ones_like(values)], axis=-1)
        jw = jac * m[..., None]
        normal = np.einsum("nhwi,nhwj->nij", jw, jac) + np.diag([1e-6, 1.0, 1.0, 1e-6, 1e-6])
        rhs = -np.einsum("nhwi,nhw->ni", jw, residual)
        step = np.linalg.solve(normal, rhs[..., None])[..., 0]
        step[:, 0] = np.clip(step[:, 0], -1.0, 1.0)
        step[:, 1:3] = np.clip(step[:, 1:3], -0.2, 0.2)
        params += step
    values, _ = sample(params)
    score = _masked_zncc(t, values[:, None], m)[:, 0]
    return params[:, 0], score
