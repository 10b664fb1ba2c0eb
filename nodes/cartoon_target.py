"""CartoonTarget: a 2D face image with its landmarks, the target of Render2D, emitted once.

Default: the generated cartoon face (its markup exact). A user image comes
with a landmarks file (68 iBUG or the markup's points; default: beside it).

YAML::

    cartoon:
      type: CartoonTarget
      params: {image: null, landmarks: null}
      inputs: {frame: src.frame}
"""

from __future__ import annotations

from nodeflow_capture.face_targets import OnceTarget, files_token
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.port_types import TARGET2D
from nodeflow_capture.retarget.targets import Target2D, load_target2d
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.ports import Output


class CartoonTarget(OnceTarget):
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
        return files_token(self.params.image, self.params.landmarks)
