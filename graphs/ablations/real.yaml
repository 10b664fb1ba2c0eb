# One real clip through the capture (ASM on the first frame and on re-detection,
# capture_core, LandmarkFusion as in capture2d.yaml), scored against the
# reference trackers' landmarks of the clip: the real-clip kind of
# graphs/ablations/capture_sweep.yaml.
#   nodeflow run graphs/ablations/real.yaml -i video=CLIP.mp4 -i reference=CLIP.npz -o OUT
name: ablation_real
description: a real clip -> ASMInit + capture_core -> NME against reference landmarks (metrics.json)
inputs:
  video: {required: true, description: "video file"}
  reference: {required: true, description: "reference landmarks .npz of the same clip"}
  fusion: {default: 0.2, description: "LandmarkFusion's rate (0: the tracked mesh as it is)"}
nodes:
  src:
    type: CameraPair
    params: {path: "${video}"}
  init:
    type: ASMInit
    inputs: {frame: src.frame, redetect: capture.lost@prev, face: capture.vertices@prev}
  capture:
    include: ../capture_core.yaml
    with: {anchor_debias: false}
    inputs: {frame: src.frame, init: init.points}
  fusion:
    type: LandmarkFusion
    params: {rate: "${fusion}"}
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, anchor: capture.landmark_fit,
             anchor_confidence: capture.landmark_confidence, visibility: capture.visibility}
  score:
    type: ReferenceMetrics
    params: {reference: "${reference}"}
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: fusion.fused}
