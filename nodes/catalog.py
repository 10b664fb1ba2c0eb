"""The face-capture node types, as registered through the ``nodeflow.nodes`` entry point."""

from nodes.delaunay import Delaunay
from nodes.laplacian_init import LaplacianInit
from nodes.synthetic_face import SyntheticFace

__nodeflow_nodes__ = [SyntheticFace, Delaunay, LaplacianInit]
