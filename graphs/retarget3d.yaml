# A clip's expression driving a 3D face mesh (SPEC §4-5): monocular capture,
# RBF retargeting onto the target's surface (2D displacements lifted onto it),
# shell-style deformation. Writes target3d/frame_*.ply, target3d.glb (morph
# targets), target3d.npz, retarget.npz, displacements.csv and the capture's files.
#   nodeflow run graphs/retarget3d.yaml -i video=CLIP.mp4 [-i target=HEAD.obj -i target_landmarks=MAP.txt] -o OUT
name: retarget3d
description: video -> capture -> RBFRetarget -> Deform3D (PLY sequence, glTF)
inputs:
  video: {required: true, description: "video file, image glob or camera:N"}
  points: {default: null, description: "first-frame points (.pts, .json or .csv) instead of the ASM"}
  target: {default: null, description: "target mesh, OBJ/PLY/glTF, y up, facing +z (default: the stylised head)"}
  target_landmarks: {default: null, description: "landmark map: the vertex of each iBUG landmark"}
  vertices: {default: 300, description: approximate mesh vertex count}
nodes:
  src:
    type: CameraPair
    params: {path: "${video}"}
  init:
    type: ASMInit
    params: {points: "${points}"}
    inputs: {frame: src.frame, redetect: capture.lost@prev, face: capture.vertices@prev}
  capture:
    include: capture_core.yaml
    with: {vertices: "${vertices}"}
    inputs: {frame: src.frame, init: init.points}
  head:
    type: HeadTarget
    params: {mesh: "${target}", landmarks: "${target_landmarks}"}
    inputs: {frame: src.frame}
  retarget:
    type: RBFRetarget
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, target: head.target@latest,
             frame: src.frame}
  deform:
    type: Deform3D
    inputs: {target: head.target@latest, rig: retarget.rig@latest, points: retarget.points,
             head: retarget.head}
  mesh_out:
    type: Mesh3DWriter
    inputs: {frame: src.frame, target: head.target@latest, vertices: deform.vertices}
  record:
    type: RetargetWriter
    inputs: {frame: src.frame, rig: retarget.rig@latest, points: retarget.points, head: retarget.head}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             confidence: capture.confidence}
outputs:
  vertices3d: deform.vertices
