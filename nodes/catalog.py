"""The face-capture node types, as registered through the ``nodeflow.nodes`` entry point."""

from nodes.asm_init import ASMInit
from nodes.camera_pair import CameraPair
from nodes.capture_writer import CaptureWriter
from nodes.delaunay import Delaunay
from nodes.feature_vertices import FeatureVertices
from nodes.landmarks_file import LandmarksFile
from nodes.laplacian_init import LaplacianInit
from nodes.lk_tracker import LKTracker
from nodes.lk_vertex_tracker import LKVertexTracker
from nodes.lm_mesh_tracker import LMMeshTracker
from nodes.markup_select import MarkupSelect
from nodes.metrics import Metrics
from nodes.particle_filter import ParticleFilter
from nodes.synthetic_face import SyntheticFace
from nodes.tracking_monitor import TrackingMonitor

__nodeflow_nodes__ = [
    CameraPair, SyntheticFace, LandmarksFile, ASMInit, MarkupSelect, Delaunay, LKTracker,
    ParticleFilter, LaplacianInit, LMMeshTracker, LKVertexTracker, FeatureVertices, TrackingMonitor, Metrics,
    CaptureWriter,
]
