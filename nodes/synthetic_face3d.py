"""SyntheticFace3D: one camera's view of a textured 3D face with exact per-vertex truth and visibility.

The harder ground truth the 2D warps of :class:`~nodeflow_capture.synthetic_face.SyntheticFace`
cannot give (SPEC, "what is ours to add"): the face of
:mod:`nodeflow_capture.stereo.synthetic` (the generated head or the Surrey Face Model,
textured with a photo) turns in 3D — up to ``yaw_deg`` and ``pitch_deg``,
so the far cheek and the sides of the nose hide themselves — while it
changes expression; optionally a textured hand crosses the mouth and a cheek
(``occluder``), a light moves over the face with a 20 % gain ramp
(``light``), and the frames are small and JPEG-compressed (``jpeg_quality``
with a small ``width``/``height``/``focal``). ``truth`` maps frame-0 image
points to this frame exactly and says which of them are visible (not turned
away or hidden behind the face, and not under the hand).

YAML::

    src:
      type: SyntheticFace3D
      params: {frames: 120, yaw_deg: 30, pitch_deg: 15, occluder: false}
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from nodeflow_capture.face_images import load_face
from nodeflow_capture.geometry import project
from nodeflow_capture.occluder import HandOccluder
from nodeflow_capture.stereo.render import Fragments
from nodeflow_capture.stereo.synthetic import (
    SceneParams,
    StereoScene,
    StereoTruth,
    TurnMotion,
    default_face,
    rig_calibration,
    surrey_face,
)
from nodeflow_capture.types import FRAME, Frame
from pydantic import Field

from nodeflow.node import Source
from nodeflow.ports import Array, Output, Value


@dataclass(frozen=True)
class VisibleTruth(StereoTruth):
    """:class:`StereoTruth` of the camera's view plus, per point, whether the camera sees it now.

    ``fragments`` are this frame's; ``covered`` the occluder's pixels (or None).
    A point is visible when the surface the camera sees at its pixel lies
    within ``tolerance_mm`` (or three pixels' worth of depth, whichever is
    more) of it.
    """

    fragments: Fragments | None = None
    covered: np.ndarray | None = None
    tolerance_mm: float = 1.5

    def visible(self, points0: np.ndarray) -> np.ndarray:
        """(n,) bool: frame-0 image points (n, 2) that the camera sees at this frame."""
        now3d = self.map3d(points0)
        xy = project(self.scene.calibration.K1, now3d)
        w, h = self.scene.calibration.image_size
        inside = np.isfinite(xy).all(axis=1) & (xy[:, 0] >= 0) & (xy[:, 0] <= w - 1) \
            & (xy[:, 1] >= 0) & (xy[:, 1] <= h - 1)
        cols = np.clip(np.rint(np.nan_to_num(xy[:, 0])).astype(int), 0, w - 1)
        rows = np.clip(np.rint(np.nan_to_num(xy[:, 1])).astype(int), 0, h - 1)
        slot = np.full(h * w, -1, np.int64)
        slot[self.fragments.pixels] = np.arange(len(self.fragments.pixels))
        seen = slot[rows * w + cols]
        tri = self.fragments.triangle[rows, cols]
        corners = self.scene.camera_vertices(self.t)[self.scene.face.triangles[np.maximum(tri, 0)]]
        depth = np.einsum("nb,nb->n", self.fragments.weights[np.maximum(seen, 0)], corners[:, :, 2])
        slack = np.maximum(self.tolerance_mm, 3.0 * now3d[:, 2] / self.scene.calibration.K1[0, 0])
        visible = inside & (seen >= 0) & (np.abs(depth - now3d[:, 2]) < slack)
        if self.covered is not None:
            visible &= ~self.covered[rows, cols]
        return visible


class SyntheticFace3D(Source):
    """A textured 3D face turning, talking, lit and covered, seen by one camera, with exact truth."""

    cacheable = False

    class Params(SceneParams):
        yaw_deg: float = Field(30.0, ge=0, description="head turn (yaw) amplitude, degrees")
        pitch_deg: float = Field(15.0, ge=0, description="head nod (pitch) amplitude, degrees")
        occluder: bool = Field(False, description="a textured hand crosses the mouth and a cheek")
        light: bool = Field(False, description="a light moving over the face and a 20 % gain ramp")
        jpeg_quality: int | None = Field(None, ge=5, le=100, description="JPEG-compress every frame "
                                         "(with a small width/height/focal: a low-resolution clip)")

    frame = Output(FRAME, "the rendered frame")
    truth = Output(Value(VisibleTruth), "maps frame-0 points to this frame; which are visible")
    first_landmarks = Output(Array((68, 2), "float32"), "true landmarks, first frame only")
    covered = Output(Array(("H", "W"), "bool"), "pixels the occluder covers (with occluder only)")

    def open(self) -> None:
        p = self.params
        photo, photo_landmarks = load_face(p.image, p.landmarks)
        face = (default_face(photo, photo_landmarks) if p.model == "default"
                else surrey_face(p.model, photo, photo_landmarks))
        self.rig = rig_calibration(p.width, p.height, p.focal, 80.0)
        motion = TurnMotion(p.frames, p.expression, 0.0, p.head_mm, p.yaw_deg, p.pitch_deg)
        self.scene = StereoScene(face, motion, self.rig, p.distance)
        marks0 = project(self.rig.K1, self.scene.camera_vertices(0)[face.landmark_vertex])
        self.occluder = HandOccluder(marks0, p.frames, p.seed) if p.occluder else None

    def length(self) -> int:
        return self.params.frames

    def _expose(self, image: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        p = self.params
        if self.occluder is not None:
            image = self.occluder.draw(image, t)
        if p.light:
            h, w = image.shape[:2]
            phase = 2 * np.pi * t / max(p.frames - 1, 1)
            yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
            across = ((xx - w / 2) * np.cos(phase) + (yy - h / 2) * np.sin(phase)) / (0.5 * w)
            image = image * (1.0 + 0.25 * across)[..., None] * (1.0 + 0.2 * t / max(p.frames - 1, 1))
        if p.noise > 0:
            image = image + p.noise * rng.standard_normal(image.shape, dtype=np.float32)
        out = np.clip(np.rint(image), 0, 255).astype(np.uint8)
        if p.jpeg_quality is not None:
            _, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, p.jpeg_quality])
            out = cv2.imdecode(data, cv2.IMREAD_COLOR)
        return out

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        p = self.params
        rng = np.random.default_rng(p.seed)
        anchor = None
        for t in range(p.frames):
            image, fragments = self.scene.render_view(self.scene.camera_vertices(t), self.rig.K1,
                                                      self.scene.backgrounds[0])
            anchor = fragments if anchor is None else anchor
            covered = None if self.occluder is None else self.occluder.mask(t, (p.height, p.width))
            out: dict[str, Any] = {
                "frame": Frame(t, t / p.fps, self._expose(image, t, rng), p.fps),
                "truth": VisibleTruth(self.scene, anchor, t, fragments, covered),
            }
            if covered is not None:
                out["covered"] = covered
            if t == 0:
                marks = self.scene.camera_vertices(0)[self.scene.face.landmark_vertex]
                out["first_landmarks"] = project(self.rig.K1, marks).astype(np.float32)
            yield round(t / p.fps * 1e6), out
