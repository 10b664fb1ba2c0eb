# Monocular capture of any clip: the face's landmarks are found on the first
# frame by the Active Shape Model (or read from a file), tracked, declared lost when tracking
# fails, and re-detected until it comes back; the written mesh is placed by the
# running mean offset of the per-frame landmark fit (LandmarkFusion).
#   nodeflow run graphs/capture2d.yaml -i video=CLIP.mp4 [-i points=FIRST.pts] -o OUT
name: capture2d
description: video -> tracked face mesh (capture.npz, capture.csv, overlay.mp4, metrics.json)
inputs:
  video: {required: true, description: "video file, image glob or camera:N"}
  points: {default: null, description: "first-frame points (.pts, .json or .csv; 68 iBUG or 44) instead of the ASM on the first frame"}
  vertices: {default: 300, description: approximate mesh vertex count}
  anchor_debias: {default: false, description: "with -i points=FILE: keep those points' offset from the per-frame landmark fit (they are corrections to keep); false: the fit also corrects a start that is off"}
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
    with: {vertices: "${vertices}", anchor_debias: "${anchor_debias}"}
    inputs: {frame: src.frame, init: init.points}
  fusion:
    type: LandmarkFusion
    params: {debias: "${anchor_debias}"}
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices, anchor: capture.landmark_fit,
             anchor_confidence: capture.landmark_confidence, visibility: capture.visibility}
  metrics:
    type: Metrics
    inputs: {mesh: capture.mesh@latest, vertices: fusion.fused}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: fusion.fused,
             confidence: capture.confidence, visibility: capture.visibility, anchor: capture.landmark_fit,
             reason: capture.lost_reason}
  landmarks:
    type: Landmarks68Writer
    params: {debias: "${anchor_debias}"}
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices,
             landmarks: init.landmarks@latest, confidence: capture.confidence,
             fit: capture.landmark_fit68, fit_confidence: capture.landmark_fit68_confidence,
             visibility: capture.visibility}
outputs:
  vertices: fusion.fused
  tracked_vertices: capture.vertices
  mesh: capture.mesh
  valid: capture.valid
  feature_points: capture.feature_points
  visibility: capture.visibility
  landmark_fit: capture.landmark_fit
