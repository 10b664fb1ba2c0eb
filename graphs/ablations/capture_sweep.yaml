# The paper's ablations of the monocular capture, on synthetic clips with exact
# ground truth (120 frames, 640x480, face 250 px tall, true first-frame points):
#   nodeflow ablate graphs/ablations/capture_sweep.yaml -o runs/ablate/capture [--executor dask]
# Batch mode: variants that differ only downstream (λ, data term, ...) reuse the
# cached clip, feature tracks and Laplacian guess.
sweep: capture
graph: synthetic.yaml
mode: batch
inputs: {frames: 120}
clips:
  astronaut: {}
  astronaut, fast mouth: {fast_mouth: true}
  faces68 helen/1002681492_1:
    inputs: {image: "${sweep_dir}/../../../shared/data/faces68/train/helen/1002681492_1.jpg"}
    needs: ../../../shared/data/faces68/train/helen/1002681492_1.jpg
  faces68 afw/1130084326_1:
    inputs: {image: "${sweep_dir}/../../../shared/data/faces68/train/afw/1130084326_1.jpg"}
    needs: ../../../shared/data/faces68/train/afw/1130084326_1.jpg
variants:
  "baseline: LK on every vertex": {inputs: {core: core_lk_vertices.yaml}}
  "LK + Laplacian": {inputs: {core: core_lk_laplacian.yaml}}
  "LK + PF + Laplacian": {inputs: {core: core_lk_pf_laplacian.yaml}}
  "full: LK + PF + Laplacian + LM (defaults)": {}
  "LM data: triangle sum (the paper)": {set: [capture/lm.data_term=triangle_sum]}
  "LM data: normalised": {set: [capture/lm.data_term=normalised]}
  "LM smoothness: umbrella on frame motion, λ = 10": {set: [capture/lm.smoothness=vector, capture/lm.lam=10]}
  "LM smoothness: eq. 4 as written, λ = 10": {set: [capture/lm.smoothness=eq4, capture/lm.lam=10]}
  "LM": {grid: {capture/lm.lam: [0, 0.1, 1, 10, 30]}}
  "LM reference: previous frame (the paper)": {set: [capture/lm.reference=previous]}
  "LM reference: previous + first": {set: [capture/lm.reference=both]}
  "LM start": {grid: {capture/lm.initial_guess: [zero, previous_velocity]}}
  "PF": {grid: {capture/pf.particles: [25, 400]}}
  "mesh": {grid: {capture/mesh.vertices: [150, 600]}}
report:
  file: metrics.json
  columns:
    vertex median px: vertex_error_px.median
    vertex p95 px: vertex_error_px.p95
    far-vertex median px: far_vertex_error_px.median
    far-vertex p95 px: far_vertex_error_px.p95
    feature median px: feature_error_px.median
    last / frame 10: last_vs_frame10
    jitter px: jitter_px
  over_time: per_frame_median_px
  histogram: vertex_error_histogram
