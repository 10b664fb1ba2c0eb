"""Render3D: pictures of the deformed 3D target, rendered offscreen with pyvista (VTK).

One plotter for the run: the mesh is added once with its vertex colours and
each frame only its points change; the camera is set from the rest mesh
(front view turned by ``azimuth`` / ``elevation``) and then kept, so head
motion shows. Frames without vertices show the target at rest. Emits each
image (for the demo's side-by-side) and optionally writes an MP4.

YAML::

    render3d:
      type: Render3D
      params: {size: [512, 512], video: null}
      inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.io.video import CODEC_DESCRIPTION, Codec, FrameWriter
from nodeflow_capture.pyvista_backend import add_face, polydata, pyvista
from nodeflow_capture.retarget.port_types import TARGET3D
from nodeflow_capture.retarget.targets import Target3D
from nodeflow_capture.types import FRAME, IMAGE, VERTICES3D, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class Render3D(Node):
    """Render the 3D target each frame (offscreen pyvista); optional MP4."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        size: tuple[int, int] = Field((512, 512), description="image width and height, px")
        azimuth: float = Field(20.0, description="camera turn from the front, degrees")
        elevation: float = Field(8.0, description="camera tilt, degrees")
        video: str | None = Field(None, description="MP4 in the run folder (null: none)")
        codec: Codec = Field("h264", description=CODEC_DESCRIPTION)

    frame = Input(FRAME, description="the source frames (timing)")
    target = Input(TARGET3D, description="the 3D target (hold it with @latest)")
    vertices = Input(VERTICES3D, optional=True, description="deformed vertices this frame")
    image = Output(IMAGE, description="the rendered frame (H,W,3) BGR")

    def open(self) -> None:
        self._writer = FrameWriter(self.run, self.params.video, codec=self.params.codec)
        self._plotter = None

    def _scene(self, target: Target3D) -> None:
        self._mesh = polydata(target.vertices, target.triangles)
        self._plotter = pyvista(True).Plotter(off_screen=True, window_size=list(self.params.size))
        self._plotter.set_background("white")
        add_face(self._plotter, self._mesh, target.colours)
        self._plotter.camera_position = "xy"
        self._plotter.reset_camera()
        self._plotter.camera.azimuth = self.params.azimuth
        self._plotter.camera.elevation = self.params.elevation
        self._plotter.camera.zoom(1.15)
        self._rest = np.asarray(target.vertices, np.float64)

    def process(self, timestamp: int, frame: Frame, target: Target3D,
                vertices: np.ndarray | None = None) -> dict[str, Any]:
        if self._plotter is None:
            self._scene(target)
        self._mesh.points = self._rest if vertices is None else np.asarray(vertices, np.float64)
        self._mesh.compute_normals(inplace=True, cell_normals=False, split_vertices=False)
        self._plotter.render()
        rgb = self._plotter.screenshot(return_img=True)
        image = np.ascontiguousarray(rgb[:, :, ::-1])
        self._writer.write(image, frame.index, frame.fps)
        return {"image": image}

    def close(self) -> None:
        self._writer.close()
        if self._plotter is not None:
            self._plotter.close()
            self._plotter = None
