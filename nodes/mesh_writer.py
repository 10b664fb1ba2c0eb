"""Mesh3DWriter: the animated 3D target — a PLY/OBJ per frame, a glTF with morph targets, ``target3d.npz``.

* ``target3d/frame_00000.ply`` (or ``.obj``): one mesh per frame with a face
  (frames without one are left out: the numbering says which);
* ``target3d.glb``: the rest mesh (with vertex colours) and one morph target
  per frame, played by an animation at the clip's frame rate (Blender: shape
  keys); frames without a face show the rest pose there;
* ``target3d.npz``: ``vertices (T, N, 3) float32`` (NaN without a face),
  ``triangles``, ``rest``, ``valid``, ``frame_index``, ``time_s``.

Frames are spilled to disk as the run goes, so memory does not grow with the clip.

YAML::

    mesh_out:
      type: Mesh3DWriter
      params: {sequence: ply, gltf: target3d.glb}
      inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from nodeflow_capture.io.run_folder import TARGET3D_NPZ
from nodeflow_capture.io.spill import FrameLog, SpillArray, spill_folder, write_npz
from nodeflow_capture.retarget.gltf import write_morph_animation
from nodeflow_capture.retarget.mesh_io import write_obj, write_ply
from nodeflow_capture.retarget.port_types import TARGET3D
from nodeflow_capture.retarget.targets import Target3D
from nodeflow_capture.types import FRAME, VERTICES3D, Frame
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input


class Mesh3DWriter(Node):
    """Write the deformed 3D target: PLY/OBJ sequence, glTF morph-target animation, target3d.npz."""

    cacheable = False

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        sequence: Literal["ply", "obj"] | None = Field("ply", description="per-frame mesh files (null: none)")
        folder: str = Field("target3d", description="folder of the per-frame files")
        gltf: str | None = Field("target3d.glb", description="glTF binary with morph targets (null: none)")
        gltf_max_frames: int = Field(3000, ge=1, description="most frames in the glTF (a morph target each)")
        npz: str | None = Field(TARGET3D_NPZ, description="arrays file (null: none)")

    frame = Input(FRAME, description="every frame")
    target = Input(TARGET3D, description="the 3D target (hold it with @latest)")
    vertices = Input(VERTICES3D, optional=True, description="deformed vertices this frame")

    def open(self) -> None:
        self._frames = SpillArray(spill_folder(self.run.out_dir), np.float32)
        self._log = FrameLog()
        self._target: Target3D | None = None
        self._fps = 30.0

    def process(self, timestamp: int, frame: Frame, target: Target3D,
                vertices: np.ndarray | None = None) -> None:
        self._target, self._fps = target, frame.fps
        valid = vertices is not None
        self._log.append(frame, valid)
        self._frames.append(vertices if valid else np.full(target.vertices.shape, np.nan, np.float32))
        if valid and self.params.sequence:
            name = f"frame_{frame.index:05d}.{self.params.sequence}"
            path = self.run.output_path(Path(self.params.folder) / name)
            if self.params.sequence == "ply":
                write_ply(path, vertices, target.triangles, target.colours)
            else:
                write_obj(path, vertices, target.triangles)

    def close(self) -> None:
        try:
            if self._target is not None and len(self._log):
                self._finish(self._target)
        finally:
            self._frames.close()

    def _finish(self, target: Target3D) -> None:
        p = self.params
        valid = self._log.valid
        if p.gltf:
            frames = self._frames.view()
            count = min(len(frames), p.gltf_max_frames)
            if count < len(frames):
                self.run.report.append(f"glTF: the first {count} of {len(frames)} frames (gltf_max_frames)")
            rest = target.vertices.astype(np.float32)
            poses = np.where(np.isnan(frames[:count]), rest[None], frames[:count])
            write_morph_animation(self.run.output_path(p.gltf), rest, target.triangles, poses, self._fps,
                                  target.colours)
            if not valid[:count].all():
                self.run.report.append(f"glTF: {int((~valid[:count]).sum())} frames without a face show the "
                                       "rest pose")
        if p.npz:
            arrays: dict[str, Any] = {
                "rest": target.vertices, "triangles": target.triangles, **self._log.arrays()}
            if target.colours is not None:
                arrays["colours"] = target.colours
            write_npz(self.run.output_path(p.npz), arrays, {"vertices": (self._frames, None)})
        self.run.report.append(f"3D target: {int(valid.sum())} of {len(valid)} frames deformed")
