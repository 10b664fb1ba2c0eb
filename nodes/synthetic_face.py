"""SyntheticFace: a clip with exact ground truth, made from one face photo.

The photo is scaled so the face is ``face_height`` px tall (brows to chin) and
centred on a ``width`` x ``height`` canvas; frame ``t`` shows it deformed by a
:class:`~nodeflow_capture.face_motion.FaceMotion` (mouth opening, smile, brow raise,
blink squeeze, small head motion), with a slow brightness change and
Gaussian noise, quantised to 8 bits like a real video. The true position in
frame ``t`` of any frame-0 point comes with every frame (``truth``).

Default image: scikit-image's astronaut (installed with the package), with
landmarks shipped in ``nodes/data/astronaut_68.json``; any image with an iBUG
``.pts`` (e.g. from ``faces68``) works too.

YAML::

    src:
      type: SyntheticFace
      params: {frames: 120, width: 640, height: 480, face_height: 250}
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import scipy.sparse as sp
from nodeflow_capture.face_images import COFFEE, load_face, place_face, shipped_image
from nodeflow_capture.face_motion import FaceMotion
from nodeflow_capture.occluder import HandOccluder
from nodeflow_capture.types import FRAME, Frame
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage

from nodeflow.cache import file_token
from nodeflow.node import Source
from nodeflow.ports import Array, Output, Value

GRID_STEP = 4


def spline_matrix(coords: np.ndarray, n: int) -> sp.csr_matrix:
    """(len(coords), n) cubic B-spline interpolation weights at fractional node ``coords``.

    Applied to B-spline coefficients (``ndimage.spline_filter``) along one
    axis it interpolates like ``map_coordinates(order=3)``; separable, so a
    full frame costs two sparse products. Nodes beyond the ends are clamped.
    """
    base = np.floor(coords).astype(int)
    rows, cols, vals = [], [], []
    for k in range(-1, 3):
        t = np.abs(coords - (base + k))
        w = np.where(t < 1, 2 / 3 - t**2 + t**3 / 2, np.where(t < 2, (2 - t) ** 3 / 6, 0.0))
        rows.append(np.arange(len(coords)))
        cols.append(np.clip(base + k, 0, n - 1))
        vals.append(w)
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(len(coords), n))


@dataclass(frozen=True)
class FaceTruth:
    """Ground truth of one synthetic frame: where every frame-0 point is now."""

    motion: FaceMotion
    t: int

    def map(self, points0: np.ndarray) -> np.ndarray:
        """(N, 2) frame-0 points → (N, 2) float64 positions in this frame, px."""
        return self.motion.forward(points0, self.t)


class SyntheticFace(Source):
    """A face clip with known motion: frames plus the exact ground truth of every point."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        image: str = Field("astronaut", description="'astronaut' or a path to a face photo")
        landmarks: str | None = Field(None, description="iBUG-68 landmarks file of the photo "
                                      "(default: the .pts beside it)")
        frames: int = Field(120, ge=1, description="clip length, frames")
        width: int = Field(640, ge=64, description="frame width, px")
        height: int = Field(480, ge=64, description="frame height, px")
        face_height: float = Field(250.0, gt=20, description="brows-to-chin height, px")
        fps: float = Field(30.0, gt=0, description="frame rate, frames/s")
        expression: float = Field(1.0, ge=0, description="expression amplitude multiplier")
        head: float = Field(1.0, ge=0, description="head-motion amplitude multiplier")
        fast_mouth: bool = Field(False, description="add a fast mouth open/close mid-clip")
        brightness: float = Field(0.06, ge=0, le=0.5, description="relative gain swing")
        noise: float = Field(1.0, ge=0, description="Gaussian noise sigma, gray levels")
        seed: int = Field(0, description="noise seed")
        cut_at: int | None = Field(None, ge=1, description="from this frame on, a scene without a face "
                                   "(scikit-image's coffee photo): tests loss detection")
        occluder: bool = Field(False, description="a textured hand crosses the mouth and a cheek (25-80 % "
                               "of the clip); ``covered`` gives its pixels")

    frame = Output(FRAME, "the rendered frame")
    truth = Output(Value(FaceTruth), "maps frame-0 points to this frame")
    landmarks = Output(Array((68, 2), "float32"), "true iBUG landmarks in this frame, px")
    first_landmarks = Output(Array((68, 2), "float32"), "true landmarks, first frame only")
    covered = Output(Array(("H", "W"), "bool"), "pixels the occluder covers (with occluder only)")

    def open(self) -> None:
        p = self.params
        bgr, lm = load_face(p.image, p.landmarks)
        self.canvas, self.landmarks0 = place_face(bgr, lm, p.width, p.height, p.face_height)
        self.motion = FaceMotion(self.landmarks0, p.frames, p.expression, p.head, p.fast_mouth)
        self.occluder = HandOccluder(self.landmarks0, p.frames, p.seed) if p.occluder else None
        ys = np.arange(GRID_STEP / 2 - 0.5, p.height, GRID_STEP)
        xs = np.arange(GRID_STEP / 2 - 0.5, p.width, GRID_STEP)
        gx, gy = np.meshgrid(xs, ys)
        self._coarse = np.c_[gx.ravel(), gy.ravel()]
        self._coarse_shape = gx.shape
        fy, fx = np.mgrid[0 : p.height, 0 : p.width].astype(np.float64)
        self._pixels = np.stack([fx, fy], axis=-1)
        offset = GRID_STEP / 2 - 0.5
        self._spline_y = spline_matrix((np.arange(p.height) - offset) / GRID_STEP, len(ys))
        self._spline_x = spline_matrix((np.arange(p.width) - offset) / GRID_STEP, len(xs)).T.tocsr()

    def length(self) -> int:
        return self.params.frames

    def cache_token(self) -> str:
        paths = [self.params.image, self.params.landmarks]
        return json.dumps([file_token(x) for x in paths if x and x != "astronaut"])

    def source_map(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """For every pixel of frame ``t``, where it comes from in frame 0: (map_x, map_y) float32.

        The head motion is inverted exactly per pixel; the expression part on a
        coarse grid, interpolated by cubic splines (error below 1e-3 px).
        """
        p, m = self.params, self.motion
        h, w = p.height, p.width
        u = m.undo_head(self._pixels.reshape(-1, 2), t).reshape(h, w, 2)
        uc = m.undo_head(self._coarse, t)
        correction = (m.solve_expression(uc, t) - uc).reshape(*self._coarse_shape, 2)
        fine = np.stack([self._spline_y @ (ndimage.spline_filter(correction[..., k], 3, mode="nearest")
                                           @ self._spline_x) for k in range(2)], axis=-1)
        q = u + fine
        return q[..., 0].astype(np.float32), q[..., 1].astype(np.float32)

    def render(self, t: int, rng: np.random.Generator) -> np.ndarray:
        """Frame ``t`` as (H, W, 3) uint8 BGR."""
        p = self.params
        map_x, map_y = self.source_map(t)
        img = cv2.remap(self.canvas, map_x, map_y, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
        n = max(p.frames - 1, 1)
        gain = 1.0 + p.brightness * np.sin(2 * np.pi * 0.8 * t / n)
        offset = 4.0 * p.brightness / 0.06 * np.sin(2 * np.pi * 1.3 * t / n) if p.brightness else 0.0
        if self.occluder is not None:
            img = self.occluder.draw(img.astype(np.float32), t)
        img = img * gain + offset
        if p.noise > 0:
            img += p.noise * rng.standard_normal(img.shape, dtype=np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def _no_face(self) -> np.ndarray:
        """A frame of another scene, the size of the clip (after ``cut_at``)."""
        scene = shipped_image(COFFEE)
        return cv2.resize(scene, (self.params.width, self.params.height), interpolation=cv2.INTER_AREA)

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        p = self.params
        rng = np.random.default_rng(p.seed)
        for t in range(p.frames):
            if p.cut_at is not None and t >= p.cut_at:
                yield round(t / p.fps * 1e6), {"frame": Frame(t, t / p.fps, self._no_face(), p.fps)}
                continue
            frame = Frame(t, t / p.fps, self.render(t, rng), p.fps)
            landmarks = self.motion.forward(self.landmarks0, t).astype(np.float32)
            out = {"frame": frame, "truth": FaceTruth(self.motion, t), "landmarks": landmarks}
            if t == 0:
                out["first_landmarks"] = landmarks
            if self.occluder is not None:
                out["covered"] = self.occluder.mask(t, (p.height, p.width))
            yield round(t / p.fps * 1e6), out

