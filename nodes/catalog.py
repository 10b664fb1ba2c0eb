"""The face-capture node types, as registered through the ``nodeflow.nodes`` entry point."""

from nodeflow_capture.asm_init import ASMInit
from nodeflow_capture.camera_pair import CameraPair
from nodeflow_capture.capture_writer import CaptureWriter
from nodeflow_capture.cartoon_target import CartoonTarget
from nodeflow_capture.deform3d import Deform3D
from nodeflow_capture.delaunay import Delaunay
from nodeflow_capture.feature_vertices import FeatureVertices
from nodeflow_capture.head_target import HeadTarget
from nodeflow_capture.landmark_anchor import LandmarkAnchor
from nodeflow_capture.landmark_fusion import LandmarkFusion
from nodeflow_capture.landmarks68_writer import Landmarks68Writer
from nodeflow_capture.landmarks_file import LandmarksFile
from nodeflow_capture.laplacian_init import LaplacianInit
from nodeflow_capture.lk_tracker import LKTracker
from nodeflow_capture.lk_vertex_tracker import LKVertexTracker
from nodeflow_capture.lm_mesh_tracker import LMMeshTracker
from nodeflow_capture.markup_select import MarkupSelect
from nodeflow_capture.mesh_writer import Mesh3DWriter
from nodeflow_capture.metrics import Metrics
from nodeflow_capture.metrics3d import Metrics3D
from nodeflow_capture.particle_filter import ParticleFilter
from nodeflow_capture.points_in_frame import PointsInFrame
from nodeflow_capture.rbf_retarget import RBFRetarget
from nodeflow_capture.reference_metrics import ReferenceMetrics
from nodeflow_capture.render2d import Render2D
from nodeflow_capture.render3d import Render3D
from nodeflow_capture.retarget_writer import RetargetWriter
from nodeflow_capture.side_by_side import SideBySide
from nodeflow_capture.stereo_match import StereoMatch
from nodeflow_capture.synthetic_face import SyntheticFace
from nodeflow_capture.synthetic_face3d import SyntheticFace3D
from nodeflow_capture.synthetic_stereo import SyntheticStereo
from nodeflow_capture.tracking_monitor import TrackingMonitor
from nodeflow_capture.triangulate import Triangulate

__nodeflow_nodes__ = [
    CameraPair, SyntheticFace, SyntheticFace3D, LandmarksFile, ASMInit, MarkupSelect, PointsInFrame,
    Delaunay, LKTracker, ParticleFilter, LaplacianInit, LMMeshTracker, LandmarkAnchor,
    LKVertexTracker, FeatureVertices, TrackingMonitor, Metrics, ReferenceMetrics, CaptureWriter,
    CartoonTarget, HeadTarget, RBFRetarget, Render2D, Deform3D, Render3D, RetargetWriter,
    Mesh3DWriter, SideBySide, SyntheticStereo, StereoMatch, Triangulate, Metrics3D,
    Landmarks68Writer, LandmarkFusion,
]
