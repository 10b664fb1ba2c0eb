# A clip's expression animating a 2D cartoon face (SPEC §4-5): monocular
# capture, RBF retargeting onto the target image, piecewise-affine warp.
# Writes cartoon.mp4, retarget.npz, displacements.csv and the capture's files.
#   nodeflow run graphs/retarget2d.yaml -i video=CLIP.mp4 [-i target=FACE.png -i target_landmarks=FACE.pts] -o OUT
name: retarget2d
description: video -> capture -> RBFRetarget -> Render2D (cartoon.mp4)
inputs:
  video: {required: true, description: "video file, image glob or camera:N"}
  points: {default: null, description: "first-frame points (.pts, .json or .csv) instead of the ASM"}
  target: {default: null, description: "target face image (default: the generated cartoon)"}
  target_landmarks: {default: null, description: "its landmarks (68 iBUG or 44; default: a .pts beside it)"}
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
  cartoon:
    type: CartoonTarget
    params: {image: "${target}", landmarks: "${target_landmarks}"}
    inputs: {frame: src.frame}
  retarget:
    type: RBFRetarget
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, target: cartoon.target@latest,
             frame: src.frame}
  render:
    type: Render2D
    inputs: {frame: src.frame, target: cartoon.target@latest, rig: retarget.rig@latest,
             points: retarget.points, head: retarget.head}
  record:
    type: RetargetWriter
    inputs: {frame: src.frame, rig: retarget.rig@latest, points: retarget.points, head: retarget.head}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             confidence: capture.confidence}
outputs:
  cartoon: render.image
