# The embedded default: a synthetic face clip with exact ground truth, captured
# by the full monocular chain and retargeted onto the generated cartoon face
# and the generated 3D stylised head. Writes capture.npz / .csv / overlay.mp4,
# metrics.json (accuracy against the ground truth), cartoon.mp4, retarget.npz,
# displacements.csv, target3d.glb / target3d/*.ply / target3d.npz,
# side_by_side.mp4 and contact_sheet.png.
#   nodeflow run graphs/demo.yaml
name: demo
description: SyntheticFace -> capture -> metrics; retarget onto a cartoon and a 3D head; side by side
inputs:
  frames: {default: 120, description: clip length}
  image: {default: astronaut, description: "face photo ('astronaut' or a path with a .pts beside it)"}
nodes:
  src:
    type: SyntheticFace
    params: {frames: "${frames}", image: "${image}"}
  init:
    type: MarkupSelect
    inputs: {landmarks: src.first_landmarks}
  capture:
    include: capture_core.yaml
    inputs: {frame: src.frame, init: init.points}
  metrics:
    type: Metrics
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, truth: src.truth}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             vertex_error: metrics.vertex_error, confidence: capture.confidence,
             visibility: capture.visibility, anchor: capture.landmark_fit, reason: capture.lost_reason}
  landmarks:
    type: Landmarks68Writer
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             landmarks: src.first_landmarks@latest, confidence: capture.confidence}
  cartoon:
    type: CartoonTarget
    inputs: {frame: src.frame}
  retarget2d:
    type: RBFRetarget
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, target: cartoon.target@latest,
             frame: src.frame}
  render2d:
    type: Render2D
    inputs: {frame: src.frame, target: cartoon.target@latest, rig: retarget2d.rig@latest,
             points: retarget2d.points, head: retarget2d.head}
  record:
    type: RetargetWriter
    inputs: {frame: src.frame, rig: retarget2d.rig@latest, points: retarget2d.points,
             head: retarget2d.head}
  head:
    type: HeadTarget
    inputs: {frame: src.frame}
  retarget3d:
    type: RBFRetarget
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, target: head.target@latest,
             frame: src.frame}
  deform:
    type: Deform3D
    inputs: {target: head.target@latest, rig: retarget3d.rig@latest, points: retarget3d.points,
             head: retarget3d.head}
  render3d:
    type: Render3D
    inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
  mesh_out:
    type: Mesh3DWriter
    inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
  show:
    type: SideBySide
    params: {sheet_frames: [0, 30, 60, 90, 119]}
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             cartoon: render2d.image, render3d: render3d.image}
outputs:
  vertices: capture.vertices
  mesh: capture.mesh
  valid: capture.valid
  truth: src.truth
