"""FeatureVertices: the feature points of a tracked mesh (its feature vertices)."""

from __future__ import annotations

from typing import Any

import numpy as np
from nodeflow_capture.types import MESH, POINTS, VERTICES, Mesh

from nodeflow.node import Node
from nodeflow.ports import Input, Output


class FeatureVertices(Node):
    """``vertices[mesh.feature_index]``: feature points refined by the mesh tracker.

    Fed back to LKTracker (``features.points@prev``), it lets LK start each
    frame from the mesh tracker's drift-free positions.
    """

    mesh = Input(MESH, description="the mesh (hold it with @latest)")
    vertices = Input(VERTICES, description="tracked vertices, px")
    points = Output(POINTS, description="feature points, px")

    def process(self, timestamp: int, mesh: Mesh, vertices: np.ndarray) -> dict[str, Any]:
        return {"points": np.ascontiguousarray(vertices[mesh.feature_index])}
