# The embedded default: a synthetic face clip with exact ground truth, captured
# by the full monocular chain; writes capture.npz / .csv / overlay.mp4 and
# metrics.json, and reports the accuracy against the ground truth.
#   nodeflow run graphs/demo.yaml
name: demo
description: SyntheticFace -> capture (LK + PF + Laplacian + LM) -> metrics and outputs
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
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices}
outputs:
  vertices: capture.vertices
