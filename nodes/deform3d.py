"""Deform3D: the 3D target mesh follows the driving points by a shell-style deformation (SPEC §5).

On the first frame the driving points (on the target surface, from
:class:`~nodeflow_capture.rbf_retarget.RBFRetarget`) and the target mesh give the
:class:`~nodeflow_capture.retarget.shell.ShellDeformer`: −k_s Δd + k_b Δ²d = 0 with the
driving points as constraints, factorised once into a response matrix. Each
frame only the constraint values change: the driving points' displacements
(already scaled, direction-adjusted and, for a monocular capture, lifted
onto the surface) give every vertex's displacement in one product; then the
head's similarity moves the whole mesh.

YAML::

    deform:
      type: Deform3D
      params: {stretch: 1.0, bend: 1.0, driving: vertices}
      inputs: {target: head.target@latest, rig: retarget.rig@latest, points: retarget.points,
               head: retarget.head}
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from nodeflow_capture.retarget import similarity
from nodeflow_capture.retarget.port_types import DRIVING, HEAD, RIG, TARGET3D
from nodeflow_capture.retarget.rig import Rig
from nodeflow_capture.retarget.shell import ShellDeformer
from nodeflow_capture.retarget.surface import SurfacePoints
from nodeflow_capture.retarget.targets import Target3D
from nodeflow_capture.types import VERTICES3D
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.errors import UserError
from nodeflow.node import Node
from nodeflow.ports import Input, Output


class Deform3D(Node):
    """Deform the 3D target so its driving points follow the retargeted displacements."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        stretch: float = Field(1.0, ge=0, description="k_s, weight of stretching")
        bend: float = Field(1.0, ge=0, description="k_b, weight of bending (model units²)")
        driving: Literal["vertices", "features"] = Field(
            "vertices", description="drive by every mapped mesh vertex or by the feature points only")
        head_motion: bool = Field(True, description="apply the head's similarity to the mesh")

    target = Input(TARGET3D, description="the 3D target (hold it with @latest)")
    rig = Input(RIG, description="the retargeting rig (hold it with @latest)")
    points = Input(DRIVING, description="driving points this frame (V,3), model units")
    head = Input(HEAD, optional=True, description="head similarity (4x4)")
    vertices = Output(VERTICES3D, description="deformed target vertices (N,3)")

    def open(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._deformer: ShellDeformer | None = None
        self._rig: Rig | None = None

    def _build(self, target: Target3D, rig: Rig) -> None:
        if rig.surface is None:
            raise UserError("Deform3D: the rig maps onto a 2D target; connect a 3D target (HeadTarget)")
        keep = rig.feature_index if self.params.driving == "features" else np.arange(len(rig.rest))
        self._keep = keep
        driving = SurfacePoints(rig.surface.triangle[keep], rig.surface.barycentric[keep])
        self._deformer = ShellDeformer(target.vertices, target.triangles, driving,
                                       self.params.stretch, self.params.bend)
        self._rig = rig

    def process(self, timestamp: int, target: Target3D, rig: Rig, points: np.ndarray,
                head: np.ndarray | None = None) -> dict[str, Any]:
        if self._deformer is None or rig is not self._rig:
            self._build(target, rig)
        moved = self._deformer.deform(points[self._keep] - rig.rest[self._keep])
        if head is not None and self.params.head_motion:
            moved = similarity.apply(head, moved)
        return {"vertices": moved.astype(np.float32)}
