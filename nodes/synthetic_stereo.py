"""SyntheticStereo: a stereo clip with exact 3D ground truth — a textured face, two calibrated cameras.

See :mod:`nodeflow_capture.stereo.synthetic`. Defaults follow the accuracy target's
rig: 640x480, focal length 800 px, the face 600 mm away, an 80 mm baseline.
The face is the generated stylised head (``model: default``) or the Surrey
Face Model (``model: PATH/sfm_3448.npz``), textured with a face photo
mapped through its landmarks. The right camera has a lower gain and an
offset, both views drift in exposure and carry noise. The calibration is
emitted with the first frame and written to the run folder in the same
OpenCV YAML as ``nodeflow calibrate`` writes.

YAML::

    src:
      type: SyntheticStereo
      params: {frames: 120, model: default}
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
from nodeflow_capture.face_images import load_face
from nodeflow_capture.geometry import project
from nodeflow_capture.stereo.port_types import CALIBRATION
from nodeflow_capture.stereo.synthetic import (
    SceneParams,
    StereoMotion,
    StereoScene,
    StereoTruth,
    default_face,
    rig_calibration,
    surrey_face,
)
from nodeflow_capture.types import FRAME, Frame
from pydantic import Field

from nodeflow.node import Source
from nodeflow.ports import Array, Output, Value


class SyntheticStereo(Source):
    """Two views of a textured 3D face with known expression and head motion, and its exact 3D truth."""

    cacheable = False

    class Params(SceneParams):
        baseline: float = Field(80.0, gt=0, description="distance between the cameras, mm")
        head_deg: float = Field(4.0, ge=0, description="head rotation amplitude, degrees")
        right_gain: float = Field(0.85, gt=0, description="right camera's gain relative to the left")
        right_offset: float = Field(10.0, description="right camera's offset, gray levels")
        exposure_drift: float = Field(0.06, ge=0, le=0.5, description="relative gain swing over the clip")
        calibration_file: str | None = Field(
            "calibration.yaml", description="where to write the rig (null: no)"
        )
        absent: tuple[int, int] | None = Field(
            None, description="frames [start, end) where the face is out of view (the wall only): tests loss"
        )

    frame = Output(FRAME, "the left view")
    right = Output(FRAME, "the right view")
    truth = Output(Value(StereoTruth), "maps frame-0 left-view points to this frame (3D, both views)")
    first_landmarks = Output(Array((68, 2), "float32"), "true left-view landmarks, first frame only")
    calibration = Output(CALIBRATION, "the rig, first frame only")

    def open(self) -> None:
        p = self.params
        photo, photo_landmarks = load_face(p.image, p.landmarks)
        face = (
            default_face(photo, photo_landmarks)
            if p.model == "default"
            else surrey_face(p.model, photo, photo_landmarks)
        )
        self.rig = rig_calibration(p.width, p.height, p.focal, p.baseline)
        motion = StereoMotion(p.frames, p.expression, p.head_deg, p.head_mm)
        self.scene = StereoScene(face, motion, self.rig, p.distance)
        if p.calibration_file and self.run.out_dir is not None:
            self.rig.save(self.run.output_path(p.calibration_file))

    def length(self) -> int:
        return self.params.frames

    def _expose(self, image: np.ndarray, gain: float, offset: float, rng: np.random.Generator) -> np.ndarray:
        out = image * gain + offset
        if self.params.noise > 0:
            out += self.params.noise * rng.standard_normal(out.shape, dtype=np.float32)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        p = self.params
        rng = np.random.default_rng(p.seed)
        anchor = None
        for t in range(p.frames):
            hidden = p.absent is not None and p.absent[0] <= t < p.absent[1]
            if hidden:
                left, right = self.scene.backgrounds
            else:
                left, right, fragments = self.scene.render(t)
                anchor = fragments if anchor is None else anchor
            swing = 1.0 + p.exposure_drift * np.sin(2 * np.pi * t / max(p.frames - 1, 1))
            swing_right = 1.0 + p.exposure_drift * np.cos(2 * np.pi * 0.7 * t / max(p.frames - 1, 1))
            time_s = t / p.fps
            out: dict[str, Any] = {
                "frame": Frame(t, time_s, self._expose(left, swing, 0.0, rng), p.fps),
                "right": Frame(
                    t, time_s, self._expose(right, p.right_gain * swing_right, p.right_offset, rng), p.fps
                ),
            }
            if not hidden and anchor is not None:
                out["truth"] = StereoTruth(self.scene, anchor, t)
            if t == 0:
                out["calibration"] = self.rig
                if not hidden:
                    marks = self.scene.camera_vertices(0)[self.scene.face.landmark_vertex]
                    out["first_landmarks"] = project(self.rig.K1, marks).astype(np.float32)
            yield round(time_s * 1e6), out
