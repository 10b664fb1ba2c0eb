"""HeadTarget: a 3D face mesh with its landmark map, the target of Deform3D, emitted once.

Default: the generated stylised head (its first 68 vertices are the
landmarks). A user mesh (OBJ/PLY/glTF, y up, facing +z) comes with a
landmark map.

YAML::

    head:
      type: HeadTarget
      params: {mesh: null, landmarks: null}
      inputs: {frame: src.frame}
"""

from __future__ import annotations

from nodeflow_capture.face_targets import OnceTarget, files_token
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.port_types import TARGET3D
from nodeflow_capture.retarget.targets import Target3D, load_target3d
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.ports import Output


class HeadTarget(OnceTarget):
    """A 3D face mesh with a landmark map (default: the generated stylised head)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        mesh: str | None = Field(None, description="OBJ/PLY/glTF, y up, facing +z (null: default head)")
        landmarks: str | None = Field(None, description="landmark map: the vertex of each iBUG landmark")
        vertices: int = Field(5000, ge=500, le=100000, description="vertex count of the default head")
        markup: str = Field("capture44", description="markup of the capture's feature points")

    target = Output(TARGET3D, description="vertices (N,3), triangles (F,3), landmarks (44,3)")

    def load(self) -> Target3D:
        p = self.params
        return load_target3d(load_markup(p.markup), p.mesh, p.landmarks, p.vertices)

    def cache_token(self) -> str:
        return files_token(self.params.mesh, self.params.landmarks)
