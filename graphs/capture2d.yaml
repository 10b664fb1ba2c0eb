# Monocular capture of a clip, from first-frame points given in a file.
#   nodeflow run graphs/capture2d.yaml -i video=CLIP.mp4 -i points=FIRST.pts -o OUT
name: capture2d
description: video + first-frame points -> tracked face mesh (capture.npz, capture.csv, overlay.mp4)
inputs:
  video: {required: true, description: "video file, image glob or camera:N"}
  points: {required: true, description: "first-frame landmarks (.pts, .json or .csv; 68 iBUG or 44 points)"}
nodes:
  src:
    type: CameraPair
    params: {path: "${video}"}
  init:
    type: LandmarksFile
    params: {path: "${points}"}
    inputs: {frame: src.frame}
  capture:
    include: capture_core.yaml
    inputs: {frame: src.frame, init: init.points}
  metrics:
    type: Metrics
    inputs: {mesh: capture.mesh@latest, vertices: capture.vertices}
  out:
    type: CaptureWriter
    inputs: {frame: src.frame, mesh: capture.mesh@latest, vertices: capture.vertices}
outputs:
  vertices: capture.vertices
