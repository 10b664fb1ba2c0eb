# One synthetic clip through a capture core chosen by -i core=..., with metrics:
# the base of the ablations (nodeflow ablate capture_sweep.yaml runs them all).
#   nodeflow run graphs/ablations/synthetic.yaml -i core=core_lk_laplacian.yaml -o OUT
name: ablation
description: SyntheticFace -> a capture core variant -> metrics against the ground truth
inputs:
  core: {default: ../capture_core.yaml, description: "capture core graph (relative to this folder)"}
  frames: {default: 120, description: clip length}
  image: {default: astronaut, description: face photo}
  fast_mouth: {default: false, description: add a fast mouth open/close}
  seed: {default: 0, description: noise seed}
  occluder: {default: false, description: a textured hand crosses the mouth and a cheek}
nodes:
  src:
    type: SyntheticFace
    params: {frames: "${frames}", image: "${image}", fast_mouth: "${fast_mouth}", seed: "${seed}",
             occluder: "${occluder}"}
  init:
    type: MarkupSelect
    inputs: {landmarks: src.first_landmarks}
  capture:
    include: "${core}"
    inputs: {frame: src.frame, init: init.points}
  metrics:
    type: Metrics
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, truth: src.truth, covered: src.covered}
