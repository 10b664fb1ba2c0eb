"""CartoonTarget and HeadTarget: the faces the capture drives (2D image, 3D mesh), emitted once.

Each loads its target when the graph opens (so a bad file fails before any
frame is read) and emits it with the first frame; consumers hold it with
``target.target@latest``. Without files, the generated defaults: the cartoon
face and the stylised head, both with exact landmarks.

YAML::

    cartoon:
      type: CartoonTarget
      params: {image: null, landmarks: null}
      inputs: {frame: src.frame}
    head:
      type: HeadTarget
      params: {mesh: null, landmarks: null}
      inputs: {frame: src.frame}
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

import nodes.retarget as retarget_package
from nodeflow.cache import file_token
from nodeflow.node import Node
from nodeflow.ports import Input, Output, Value
from nodes.markup import load_markup
from nodes.retarget.targets import Target2D, Target3D, load_target2d, load_target3d
from nodes.types import FRAME, Frame

TARGET2D = Value(Target2D)
TARGET3D = Value(Target3D)
TARGET = Value((Target2D, Target3D))


def retarget_code_token(*files: str | None) -> str:
    """Cache token of the retargeting library's modules and the given input files."""
    modules = sorted(Path(retarget_package.__file__).parent.glob("*.py"))
    return json.dumps([file_token(p) for p in (*files, *modules) if p])


class _OnceTarget(Node):
    frame = Input(FRAME, description="frames (the first one carries the target)")

    def open(self) -> None:
        self._target = self.load()
        self._sent = False

    def reset(self) -> None:
        self._sent = False

    def process(self, timestamp: int, frame: Frame) -> dict[str, Any] | None:
        if self._sent:
            return None
        self._sent = True
        return {"target": self._target}


class CartoonTarget(_OnceTarget):
    """A 2D face image with its landmarks (default: the generated cartoon face)."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        image: str | None = Field(None, description="target image (null: the generated cartoon)")
        landmarks: str | None = Field(None, description="its landmarks (.pts/.json/.csv; default: beside it)")
        markup: str = Field("capture44", description="markup of the capture's feature points")

    target = Output(TARGET2D, description="image (H,W,3) and landmarks (44,2) px")

    def load(self) -> Target2D:
        return load_target2d(load_markup(self.params.markup), self.params.image, self.params.landmarks)

    def cache_token(self) -> str:
        return retarget_code_token(self.params.image, self.params.landmarks)


class HeadTarget(_OnceTarget):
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
        return retarget_code_token(self.params.mesh, self.params.landmarks)
