"""RBFRetarget: the captured expression carried onto a target face (SPEC §4), head motion apart.

On the first frame with vertices it builds the :class:`~nodeflow_capture.retarget.rig.Rig`
(multiquadric RBF with per-centre widths, trained on the feature points and
the target's landmarks; the first-frame mesh mapped onto the target; the
displacement scale of eqs. 12–13) and emits it once. Every frame with
vertices it emits the driving points in the target's head frame and the
head's similarity; frames without vertices (a lost face) emit nothing.

Variants (ablations): ``affine`` on/off; ``correspondence: features`` (the
RBF's centres are the feature points) or ``vertices`` (every mesh vertex,
carried piecewise-affinely through the features' triangulation);
``displacement: edge_ratio`` (eqs. 12–13) or ``local`` (the RBF's Jacobian);
``head_motion: separate`` (default: expression in the head's frame, head
motion applied to the whole target), ``pose3d`` (monocular captures: the
head's 3D pose from the stable points against a generic face, so turns and
nods out of the image plane are not read as expression; needs ``frame``),
``ignore`` (the target's head stays still) or ``raw`` (plain displacements,
as in the paper).

YAML::

    retarget:
      type: RBFRetarget
      inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, target: cartoon.target@latest}
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.port_types import DRIVING, HEAD, RIG, TARGET
from nodeflow_capture.retarget.rig import Rig, build_rig
from nodeflow_capture.retarget.targets import Target2D, Target3D
from nodeflow_capture.types import FRAME, MESH, Frame, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output

SOURCE_VERTICES = Array(("V", "D"))


class RBFRetarget(Node):
    """Map the first-frame mesh onto the target with an RBF; per frame, the retargeted driving points."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        affine: bool = Field(True, description="add an affine term to the RBF")
        correspondence: Literal["features", "vertices"] = Field(
            "features", description="RBF centres: the feature points, or every mesh vertex")
        displacement: Literal["edge_ratio", "local"] = Field(
            "edge_ratio", description="scale displacements by the edge-length ratio, or by the RBF Jacobian")
        head_motion: Literal["separate", "pose3d", "ignore", "raw"] = Field(
            "separate", description="head motion apart (image similarity / monocular 3D pose) / dropped / "
                                    "not separated")
        focal: float | None = Field(None, gt=0, description="camera focal length for pose3d, px (default: "
                                    "the image width)")
        markup: str = Field("capture44", description="markup naming the stable points")

    mesh = Input(MESH, description="the capture's mesh (hold it with @latest)")
    vertices = Input(SOURCE_VERTICES, optional=True, description="tracked vertices (V,2) px or (V,3)")
    target = Input(TARGET, description="the target (hold it with @latest)")
    frame = Input(FRAME, optional=True, description="the frames (their size, for head_motion pose3d)")
    rig = Output(RIG, description="the first-frame mapping, emitted once")
    points = Output(DRIVING, description="driving points in the target's head frame (V,2|3)")
    head = Output(HEAD, description="head similarity in target space (3x3 or 4x4)")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._rig: Rig | None = None

    def process(self, timestamp: int, mesh: Mesh, target: Target2D | Target3D,
                vertices: np.ndarray | None = None, frame: Frame | None = None) -> dict[str, Any] | None:
        if vertices is None:
            return None
        out: dict[str, Any] = {}
        if self._rig is None:
            p = self.params
            size = frame.shape[::-1] if frame is not None else None
            self._rig = build_rig(vertices, mesh.triangles, mesh.feature_index, load_markup(p.markup).stable,
                                  target, p.correspondence, p.affine, p.displacement, p.head_motion,
                                  image_size=size, focal=p.focal)
            out["rig"] = self._rig
        points, head = self._rig.transfer(vertices)
        out.update(points=points, head=head)
        return out
