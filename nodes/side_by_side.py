"""SideBySide: the demo's picture — source with mesh | cartoon | 3D target — as an MP4 and a contact sheet.

Panels are scaled to the source frame's height and labelled; a frame with
no face says so on the source panel. The contact sheet stacks the chosen
frames' rows (half size) into one PNG.

YAML::

    show:
      type: SideBySide
      params: {video: side_by_side.mp4, sheet: contact_sheet.png, sheet_frames: [0, 30, 60, 90]}
      inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
               cartoon: render.image, render3d: render3d.image}
"""

from __future__ import annotations

import cv2
import numpy as np
from nodeflow_capture.io.overlay import draw_mesh
from nodeflow_capture.io.video import CODEC_DESCRIPTION, Codec, FrameWriter
from nodeflow_capture.types import FRAME, IMAGE, MESH, VERTICES, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input


def labelled(image: np.ndarray, height: int, label: str) -> np.ndarray:
    """``image`` scaled to ``height`` px with ``label`` written in its top-left corner."""
    scale = height / image.shape[0]
    out = cv2.resize(image, (round(image.shape[1] * scale), height), interpolation=cv2.INTER_AREA)
    cv2.putText(out, label, (10, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 4, cv2.LINE_AA)
    cv2.putText(out, label, (10, 26), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (30, 30, 30), 2, cv2.LINE_AA)
    return out


class SideBySide(Node):
    """Source with mesh | cartoon | 3D render, side by side: MP4 and contact sheet PNG."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        video: str | None = Field("side_by_side.mp4", description="MP4 in the run folder (null: none)")
        codec: Codec = Field("h264", description=CODEC_DESCRIPTION)
        sheet: str | None = Field("contact_sheet.png", description="contact sheet PNG (null: none)")
        sheet_frames: list[int] = Field([0, 25, 50, 75, 100], description="frame indices on the sheet")

    frame = Input(FRAME, description="source frames")
    mesh = Input(MESH, optional=True, description="the capture's mesh (hold it with @latest)")
    vertices = Input(VERTICES, optional=True, description="tracked vertices, px")
    cartoon = Input(IMAGE, optional=True, description="Render2D's image")
    render3d = Input(IMAGE, optional=True, description="Render3D's image")

    def open(self) -> None:
        self._writer = FrameWriter(self.run, self.params.video, codec=self.params.codec)
        self._rows: list[np.ndarray] = []

    def process(self, timestamp: int, frame: Frame, mesh: Mesh | None = None,
                vertices: np.ndarray | None = None,
                cartoon: np.ndarray | None = None, render3d: np.ndarray | None = None) -> None:
        height = frame.shape[0]
        if mesh is not None and vertices is not None:
            source = draw_mesh(frame.bgr, vertices, mesh.triangles, vertices[mesh.feature_index])
            label = f"capture  frame {frame.index}"
        else:
            source, label = frame.bgr, f"no face  frame {frame.index}"
        panels = [labelled(source, height, label)]
        if cartoon is not None:
            panels.append(labelled(cartoon, height, "cartoon (Render2D)"))
        if render3d is not None:
            panels.append(labelled(render3d, height, "3D target (Deform3D)"))
        row = np.hstack(panels)
        self._writer.write(row, frame.index, frame.fps)
        if self.params.sheet and frame.index in self.params.sheet_frames:
            half = (row.shape[1] // 2, row.shape[0] // 2)
            self._rows.append(cv2.resize(row, half, interpolation=cv2.INTER_AREA))

    def close(self) -> None:
        self._writer.close()
        if self.params.sheet and self._rows:
            width = max(r.shape[1] for r in self._rows)
            rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255)
                    for r in self._rows]
            cv2.imwrite(str(self.run.output_path(self.params.sheet)), np.vstack(rows))
