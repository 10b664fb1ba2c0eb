"""Delaunay: a uniform quality triangle mesh over the face region (SPEC §1).

The region is the polygon of the markup's outline (the jaw line closed above
the brows); every feature point is a mesh vertex; Shewchuk's Triangle (the
``triangle`` package, which the paper cites) adds Steiner points so that
triangles are of roughly equal area with angles of at least ``min_angle``.

YAML::

    mesh:
      type: Delaunay
      params: {vertices: 300, holes: []}
      inputs: {points: init.points}
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.capture.meshing import build_mesh, repose
from nodeflow_capture.markup import load_markup
from nodeflow_capture.types import MESH, POINTS, Mesh
from pydantic import BaseModel, ConfigDict, Field

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class Delaunay(Node):
    """A uniform triangle mesh over the face region with the feature points as vertices.

    Runs when feature points arrive (the first frame, a re-detection) and emits
    the mesh then; consumers hold it with ``delaunay.mesh@latest``. After the
    first mesh, new points re-pose that mesh (same triangles and vertex
    numbering, :func:`repose`) unless ``rebuild`` is set.
    """

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        markup: str = Field("capture44", description="markup that names outline and holes")
        vertices: int = Field(300, ge=50, le=20000, description="approximate vertex count")
        min_triangle_area: float = Field(40.0, ge=0, description="fewer vertices on small faces, aiming at "
                                         "triangles of this area, px² (never fewer than the feature points "
                                         "and ten more; 0: always `vertices`)")
        min_angle: float = Field(30.0, ge=10, le=34, description="minimum triangle angle, deg")
        holes: list[str] = Field(default_factory=list, description="markup holes to leave out")
        rebuild: bool = Field(False, description="triangulate anew on every re-detection")

    points = Input(POINTS, description="feature points in markup order, px")
    mesh = Output(MESH, description="vertices (V,2) px, triangles (F,3), feature_index (H,)")

    def open(self) -> None:
        self.markup = load_markup(self.params.markup)
        self.reset()

    def reset(self) -> None:
        self._first: Mesh | None = None

    def process(self, timestamp: int, points: np.ndarray) -> dict[str, Any]:
        p = self.params
        if self._first is not None and not p.rebuild:
            return {"mesh": repose(self._first, points)}
        mesh = build_mesh(points, self.markup, p.vertices, p.min_angle, tuple(p.holes),
                          p.min_triangle_area)
        self._first = mesh
        return {"mesh": mesh}
