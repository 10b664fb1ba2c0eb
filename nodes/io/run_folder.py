"""The run folder: the names of the files a capture writes and of the arrays in them.

Writers (CaptureWriter, RetargetWriter, Mesh3DWriter, Render2D) and readers
(``nodeflow view``, ``nodeflow evaluate``) take the names from here, so a
file or an array is named in one place. `docs/formats.md`
describes the same.
"""

from __future__ import annotations

CAPTURE_NPZ = "capture.npz"
CAPTURE_CSV = "capture.csv"
LANDMARKS68_CSV = "landmarks68.csv"
OVERLAY_MP4 = "overlay.mp4"
SOURCE_MP4 = "source.mp4"
METRICS_JSON = "metrics.json"
RETARGET_NPZ = "retarget.npz"
TARGET3D_NPZ = "target3d.npz"
CARTOON_MP4 = "cartoon.mp4"
MANIFEST_JSON = "manifest.json"
CAPTURE3D_DIR = "capture3d"


class FrameKeys:
    """The per-frame bookkeeping every per-frame ``.npz`` has (T frames)."""

    VALID = "valid"                          # (T,) bool
    FRAME_INDEX = "frame_index"              # (T,)
    TIME_S = "time_s"                        # (T,)
    TIMESTAMP_US = "timestamp_us"            # (T,)


class CaptureKeys(FrameKeys):
    """Arrays of ``capture.npz`` (T frames, V vertices, H feature points, F triangles)."""

    VERTICES = "vertices"                    # (T, V, 2) float32 px, NaN on invalid frames
    TRIANGLES = "triangles"                  # (F, 3)
    REFERENCE_VERTICES = "reference_vertices"  # (V, 2) the mesh on its first frame
    FEATURE_INDEX = "feature_index"          # (H,) the vertex of each feature point
    FEATURE_POINTS = "feature_points"        # (T, H, 2)
    VERTEX_ERROR = "vertex_error"            # (T, V) px against ground truth
    FEATURE_CONFIDENCE = "feature_confidence"  # (T, H) LK, 0..1
    VISIBILITY = "visibility"                # (T, V) 0..1
    LANDMARK_FIT = "landmark_fit"            # (T, H, 2) the per-frame landmark estimate
    LOST_REASON = "lost_reason"              # (T,) str
    VERTICES3D = "vertices3d"                # (T, V, 3) mm, left camera frame
    REPROJECTION_ERROR = "reprojection_error"  # (T, V) px
