# Stereo capture with exact 3D ground truth: SyntheticStereo renders a textured
# face (expression + head motion) from two calibrated cameras; the left view is
# captured by the monocular chain, its mesh found in the right view along the
# epipolar lines (StereoMatch) and tracked there too; every vertex is
# triangulated every frame. Writes capture.npz (with vertices3d and
# reprojection_error), capture3d/*.ply, calibration.yaml, metrics.json (left
# view, px) and metrics3d.json (3D, mm); the 3D capture then drives the
# generated 3D head in full 3D (target3d.glb, target3d.npz).
#   nodeflow run graphs/demo_stereo.yaml -o runs/stereo
name: demo_stereo
description: SyntheticStereo -> capture in both views -> Triangulate -> 3D metrics
inputs:
  frames: {default: 120, description: clip length}
  model: {default: default, description: "'default' (stylised head) or a Surrey Face Model .npz"}
# Both views' LM smoothness at a fixed weight (lam_at 0): the depth is the
# difference of the two views' errors, which a weight that each view sets from
# its own image decorrelates (stylised head 0.31 / 1.23 mm fixed in both, 0.36 /
# 1.31 following the error, 0.38 / 1.49 with only the right view fixed).
nodes:
  src:
    type: SyntheticStereo
    params: {frames: "${frames}", model: "${model}"}
  init:
    type: MarkupSelect
    inputs: {landmarks: src.first_landmarks}
  left:
    include: capture_core.yaml
    with: {lam_at: 0}
    inputs: {frame: src.frame, init: init.points}
  match:
    type: StereoMatch
    inputs: {frame: src.frame, right: src.right, mesh: left.mesh@latest, camera: src.calibration@latest}
  right:
    include: capture_view.yaml
    with: {lam_at: 0}
    inputs: {frame: src.right, mesh: match.right_mesh, init: match.points}
  tri:
    type: Triangulate
    inputs: {left: left.vertices, right: right.vertices, camera: src.calibration@latest}
  metrics:
    type: Metrics
    inputs: {mesh: left.mesh@latest, vertices: left.vertices, truth: src.truth}
  metrics3d:
    type: Metrics3D
    inputs: {mesh: left.mesh@latest, vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error,
             truth: src.truth}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: left.mesh@latest, vertices: left.vertices, confidence: left.confidence,
             vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error}
  head:
    type: HeadTarget
    inputs: {frame: src.frame}
  retarget:
    type: RBFRetarget
    inputs: {mesh: left.mesh@latest, vertices: tri.vertices3d, target: head.target@latest}
  deform:
    type: Deform3D
    inputs: {target: head.target@latest, rig: retarget.rig@latest, points: retarget.points,
             head: retarget.head}
  mesh_out:
    type: Mesh3DWriter
    params: {sequence: null}
    inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
outputs:
  vertices3d: tri.vertices3d
