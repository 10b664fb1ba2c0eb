# Ablations of the stereo capture on SyntheticStereo (exact 3D truth; the
# issue's rig: 640x480, f 800 px, face 600 mm away, baseline 80 mm, 120 frames):
#   nodeflow ablate graphs/ablations/stereo_sweep.yaml -o runs/ablate/stereo [--executor dask]
sweep: stereo
graph: stereo.yaml
mode: stream
inputs: {frames: 120}
clips:
  stylised head: {kind: stylised head}
  Surrey Face Model:
    kind: Surrey Face Model
    inputs: {model: "${sweep_dir}/../../../shared/data/models3d/sfm/sfm_3448.npz"}
    needs: ../../../shared/data/models3d/sfm/sfm_3448.npz
variants:
  "defaults": {}
  "matching window": {grid: {match.window: [3, 10]}}
  "linear triangulation only (no refinement)": {set: [tri.refine=0]}
  "equal cameras (no gain, offset or drift)": {set: [src.right_gain=1, src.right_offset=0, src.exposure_drift=0]}
  "strong gain difference (0.6, +30)": {set: [src.right_gain=0.6, src.right_offset=30]}
  "baseline": {grid: {src.baseline: [50, 120]}}
  "face at 900 mm": {set: [src.distance=900]}
  "noise sigma 3": {set: [src.noise=3]}
report:
  file: metrics3d.json
  columns:
    3D median mm: vertex_error_mm.median
    3D p95 mm: vertex_error_mm.p95
    reprojection mean px: reprojection_error_px.mean
