# One 3D synthetic clip (SyntheticFace3D: a textured face turning in 3D, with
# optional hand, moving light or low resolution) through a capture core, with
# metrics against the exact truth (visible and hidden vertices apart): the 3D
# kind of graphs/ablations/capture_sweep.yaml.
#   nodeflow run graphs/ablations/synthetic3d.yaml [-i occluder=true] -o OUT
name: ablation3d
description: SyntheticFace3D -> a capture core variant -> metrics (visible vertices) against the exact truth
inputs:
  core: {default: ../capture_core.yaml, description: "capture core graph (relative to this folder)"}
  frames: {default: 120, description: clip length}
  model: {default: default, description: "'default' (stylised head) or a Surrey Face Model .npz"}
  yaw_deg: {default: 30, description: "head turn amplitude, degrees"}
  pitch_deg: {default: 15, description: "head nod amplitude, degrees"}
  occluder: {default: false, description: a textured hand crosses the mouth and a cheek}
  light: {default: false, description: "a moving light and a 20 % gain ramp"}
  width: {default: 640, description: "frame width, px"}
  height: {default: 480, description: "frame height, px"}
  focal: {default: 800, description: "focal length, px"}
  jpeg_quality: {default: null, description: "JPEG-compress every frame (quality 5-100)"}
  seed: {default: 0, description: "the hand's texture and the image noise"}
nodes:
  src:
    type: SyntheticFace3D
    params: {frames: "${frames}", model: "${model}", yaw_deg: "${yaw_deg}", pitch_deg: "${pitch_deg}",
             occluder: "${occluder}", light: "${light}", width: "${width}", height: "${height}",
             focal: "${focal}", jpeg_quality: "${jpeg_quality}", seed: "${seed}"}
  init:
    type: MarkupSelect
    inputs: {landmarks: src.first_landmarks}
  capture:
    include: "${core}"
    inputs: {frame: src.frame, init: init.points}
  metrics:
    type: Metrics
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, truth: src.truth, covered: src.covered}
