# The stereo chain alone, for sweeps: SyntheticStereo -> capture in both views ->
# Triangulate -> Metrics3D (metrics3d.json); nothing else is written.
name: stereo_ablation
description: SyntheticStereo -> left capture, StereoMatch, right capture -> Triangulate -> Metrics3D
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
    params: {frames: "${frames}", model: "${model}", calibration_file: null}
  init:
    type: MarkupSelect
    inputs: {landmarks: src.first_landmarks}
  left:
    include: ../capture_core.yaml
    with: {lam_at: 0}
    inputs: {frame: src.frame, init: init.points}
  match:
    type: StereoMatch
    inputs: {frame: src.frame, right: src.right, mesh: left.mesh@latest, camera: src.calibration@latest}
  right:
    include: ../capture_view.yaml
    with: {lam_at: 0}
    inputs: {frame: src.right, mesh: match.right_mesh, init: match.points}
  tri:
    type: Triangulate
    inputs: {left: left.vertices, right: right.vertices, camera: src.calibration@latest}
  metrics3d:
    type: Metrics3D
    inputs: {mesh: left.mesh@latest, vertices3d: tri.vertices3d, reprojection_error: tri.reprojection_error,
             truth: src.truth}
outputs:
  vertices3d: tri.vertices3d
