"""The face-capture node types, as registered through the ``nodeflow.nodes`` entry point."""

from nodes.asm_init import ASMInit
from nodes.camera_pair import CameraPair
from nodes.capture_writer import CaptureWriter
from nodes.cartoon_target import CartoonTarget
from nodes.deform3d import Deform3D
from nodes.delaunay import Delaunay
from nodes.feature_vertices import FeatureVertices
from nodes.head_target import HeadTarget
from nodes.landmark_anchor import LandmarkAnchor
from nodes.landmarks68_writer import Landmarks68Writer
from nodes.landmarks_file import LandmarksFile
from nodes.laplacian_init import LaplacianInit
from nodes.lk_tracker import LKTracker
from nodes.lk_vertex_tracker import LKVertexTracker
from nodes.lm_mesh_tracker import LMMeshTracker
from nodes.markup_select import MarkupSelect
from nodes.mesh_writer import Mesh3DWriter
from nodes.metrics import Metrics
from nodes.metrics3d import Metrics3D
from nodes.particle_filter import ParticleFilter
from nodes.points_in_frame import PointsInFrame
from nodes.rbf_retarget import RBFRetarget
from nodes.reference_metrics import ReferenceMetrics
from nodes.render2d import Render2D
from nodes.render3d import Render3D
from nodes.retarget_writer import RetargetWriter
from nodes.side_by_side import SideBySide
from nodes.stereo_match import StereoMatch
from nodes.synthetic_face import SyntheticFace
from nodes.synthetic_face3d import SyntheticFace3D
from nodes.synthetic_stereo import SyntheticStereo
from nodes.tracking_monitor import TrackingMonitor
from nodes.triangulate import Triangulate

__nodeflow_nodes__ = [
    CameraPair, SyntheticFace, SyntheticFace3D, LandmarksFile, ASMInit, MarkupSelect, PointsInFrame,
    Delaunay, LKTracker, ParticleFilter, LaplacianInit, LMMeshTracker, LandmarkAnchor,
    LKVertexTracker, FeatureVertices, TrackingMonitor, Metrics, ReferenceMetrics, CaptureWriter,
    CartoonTarget, HeadTarget, RBFRetarget, Render2D, Deform3D, Render3D, RetargetWriter,
    Mesh3DWriter, SideBySide, SyntheticStereo, StereoMatch, Triangulate, Metrics3D,
    Landmarks68Writer,
]
