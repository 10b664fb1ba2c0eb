"""Render2D: the cartoon animation — the target image warped piecewise-affinely by the driving mesh (SPEC §5).

Each frame the target mesh (the driving points, :class:`~nodeflow_capture.rbf_retarget.RBFRetarget`)
is moved to this frame's positions and the image warped triangle by triangle
with bilinear colour interpolation; outside the mesh the image stays. The
head's similarity is then applied to the whole picture (its border colour
extended), so a head tilt tilts the drawing rather than smearing its
features. Frames without a face show the target at rest. Writes an MP4 and,
on request, PNG frames; emits each image for other nodes (the demo's
side-by-side).

YAML::

    render:
      type: Render2D
      params: {video: cartoon.mp4, frames_dir: null}
      inputs: {frame: src.frame, target: cartoon.target@latest, rig: retarget.rig@latest,
               points: retarget.points, head: retarget.head}
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from nodeflow_capture.io.run_folder import CARTOON_MP4
from nodeflow_capture.io.video import CODEC_DESCRIPTION, Codec, FrameWriter
from nodeflow_capture.retarget.port_types import DRIVING, HEAD, RIG, TARGET2D
from nodeflow_capture.retarget.rig import Rig
from nodeflow_capture.retarget.targets import Target2D
from nodeflow_capture.retarget.warp2d import PiecewiseAffineWarp
from nodeflow_capture.types import FRAME, IMAGE, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Output


class Render2D(Node):
    """Warp the 2D target by the retargeted mesh each frame; MP4 and optional PNG frames."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        video: str | None = Field(CARTOON_MP4, description="MP4 in the run folder (null: none)")
        codec: Codec = Field("h264", description=CODEC_DESCRIPTION)
        frames_dir: str | None = Field(None, description="folder for PNG frames (null: none)")
        head_motion: bool = Field(True, description="apply the head's similarity to the picture")

    frame = Input(FRAME, description="the source frames (timing)")
    target = Input(TARGET2D, description="the 2D target (hold it with @latest)")
    rig = Input(RIG, optional=True, description="the retargeting rig (hold it with @latest)")
    points = Input(DRIVING, optional=True, description="driving points this frame, target px")
    head = Input(HEAD, optional=True, description="head similarity (3x3)")
    image = Output(IMAGE, description="the rendered frame (H,W,3) BGR")

    def open(self) -> None:
        self._writer = FrameWriter(self.run, self.params.video, self.params.frames_dir, self.params.codec)
        self._warp: PiecewiseAffineWarp | None = None
        self.rendered = 0

    def process(self, timestamp: int, frame: Frame, target: Target2D, rig: Rig | None = None,
                points: np.ndarray | None = None, head: np.ndarray | None = None) -> dict[str, Any]:
        image = target.image
        if rig is not None and points is not None:
            if rig.dims != 2:
                raise UserError("Render2D: the rig maps onto a 3D target; connect a CartoonTarget")
            if self._warp is None:
                self._warp = PiecewiseAffineWarp(target.image, rig.rest, rig.triangles)
            image = self._warp.render(points)
            if head is not None and self.params.head_motion and not np.allclose(head, np.eye(3)):
                h, w = image.shape[:2]
                image = cv2.warpAffine(image, head[:2], (w, h), flags=cv2.INTER_LINEAR,
                                       borderMode=cv2.BORDER_REPLICATE)
            self.rendered += 1
        self._writer.write(image, frame.index, frame.fps)
        return {"image": image}

    def close(self) -> None:
        self._writer.close()
