# Stereo capture of a synchronised, calibrated pair (SPEC §3): the left view
# is captured by the monocular chain (ASM on the first frame, or a points
# file), its mesh is found in the right view along the epipolar lines and
# tracked there too, and every vertex is triangulated every frame with the
# calibration (OpenCV YAML from `nodeflow calibrate`). Writes capture.npz
# (with vertices3d (T,V,3) mm and reprojection_error (T,V) px), capture3d/*.ply,
# capture.csv, overlay.mp4 and metrics3d.json.
#   nodeflow run graphs/capture3d.yaml -i video=left.mp4 -i right=right.mp4 -i calibration=calibration.yaml -o OUT
name: capture3d
description: two calibrated views -> capture in both -> Triangulate (vertices3d, PLY per frame)
inputs:
  video: {required: true, description: "left view: video file, image glob or camera:N"}
  right: {required: true, description: "right view, same form and length"}
  calibration: {required: true, description: "stereo calibration, OpenCV YAML (nodeflow calibrate)"}
  points: {default: null, description: "left first-frame points (.pts, .json or .csv) instead of the ASM"}
  vertices: {default: 300, description: approximate mesh vertex count}
  anchor_debias: {default: false, description: "with -i points=FILE: keep those points' offset from the per-frame landmark fit (they are corrections to keep); false: the fit also corrects a start that is off"}
# Both views' LM smoothness at a fixed weight (lam_at 0): the depth is the
# difference of the two views' errors, which a weight that each view sets from
# its own image decorrelates (stylised head 0.31 / 1.23 mm fixed in both, 0.36 /
# 1.31 following the error, 0.38 / 1.49 with only the right view fixed).
nodes:
  src:
    type: CameraPair
    params: {path: "${video}", right: "${right}"}
  init:
    type: ASMInit
    params: {points: "${points}"}
    inputs: {frame: src.frame, redetect: left.lost@prev, face: left.vertices@prev}
  left:
    include: capture_core.yaml
    with: {vertices: "${vertices}", anchor_debias: "${anchor_debias}", lam_at: 0}
    inputs: {frame: src.frame, init: init.points}
  match:
    type: StereoMatch
    static: {calibration: "${calibration}"}
    inputs: {frame: src.frame, right: src.right, mesh: left.mesh@latest}
  right:
    include: capture_view.yaml
    with: {lam_at: 0}
    inputs: {frame: src.right, mesh: match.right_mesh, init: match.points}
  tri:
    type: Triangulate
    static: {calibration: "${calibration}"}
    inputs: {left: left.vertices, right: right.vertices}
  metrics3d:
    type: Metrics3D
    inputs: {mesh: left.mesh@latest, vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: left.mesh@latest, vertices: left.vertices, confidence: left.confidence,
             vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error,
             visibility: left.visibility, anchor: left.landmark_fit, reason: left.lost_reason}
outputs:
  vertices3d: tri.vertices3d
