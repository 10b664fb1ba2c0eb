# The ablations of the monocular capture: on synthetic clips with exact ground
# truth (120 frames, 640x480, face 250 px tall, true first-frame points; one with
# a hand crossing the face, the 3D one with three hand textures) and on the real
# clips, scored against the reference trackers' landmarks (graphs/ablations/real.yaml; skipped without the shared data):
#   nodeflow ablate graphs/ablations/capture_sweep.yaml -o runs/ablate/capture [--executor dask]
# Batch mode: variants that differ only downstream (λ, data term, ...) reuse the
# cached clip, feature tracks and Laplacian guess. Variants that swap the capture
# core (-i core=...) run on the synthetic clips only.
sweep: capture
graph: synthetic.yaml
mode: batch
inputs: {frames: 120}
clips:
  astronaut: {kind: 2D synthetic}
  astronaut, fast mouth: {inputs: {fast_mouth: true}, kind: 2D synthetic}
  faces68 helen/1002681492_1:
    kind: 2D synthetic
    inputs: {image: "${sweep_dir}/../../../shared/data/faces68/train/helen/1002681492_1.jpg"}
    needs: ../../../shared/data/faces68/train/helen/1002681492_1.jpg
  faces68 afw/1130084326_1:
    kind: 2D synthetic
    inputs: {image: "${sweep_dir}/../../../shared/data/faces68/train/afw/1130084326_1.jpg"}
    needs: ../../../shared/data/faces68/train/afw/1130084326_1.jpg
  astronaut, a hand over the face: {inputs: {occluder: true}, kind: 2D synthetic}
  "3D: head turns to ±30° yaw, ±15° pitch": {graph: synthetic3d.yaml, kind: 3D synthetic}
  "3D: a hand over the mouth and a cheek": {graph: synthetic3d.yaml, kind: 3D synthetic, inputs: {occluder: true}}
  "3D: the hand, hand texture 1": {graph: synthetic3d.yaml, kind: 3D synthetic, inputs: {occluder: true, seed: 1}}
  "3D: the hand, hand texture 2": {graph: synthetic3d.yaml, kind: 3D synthetic, inputs: {occluder: true, seed: 2}}
  "3D: a moving light, a 20 % gain ramp": {graph: synthetic3d.yaml, kind: 3D synthetic, inputs: {light: true}}
  "3D: 176x144, JPEG quality 30":
    graph: synthetic3d.yaml
    kind: 3D synthetic
    inputs: {width: 176, height: 144, focal: 220, jpeg_quality: 30}
  "real: single_face":
    graph: real.yaml
    kind: real
    inputs: {video: "${sweep_dir}/../../../shared/data/video/single_face.mp4",
             reference: "${sweep_dir}/../../../shared/data/reference/single_face.npz"}
    needs: ../../../shared/data/reference/single_face.npz
  "real: carphone_pristine":
    graph: real.yaml
    kind: real
    inputs: {video: "${sweep_dir}/../../../shared/data/video/carphone_pristine.mp4",
             reference: "${sweep_dir}/../../../shared/data/reference/carphone_pristine.npz"}
    needs: ../../../shared/data/reference/carphone_pristine.npz
variants:
  "baseline: LK on every vertex": {inputs: {core: core_lk_vertices.yaml}}
  "LK + Laplacian": {inputs: {core: core_lk_laplacian.yaml}}
  "LK + PF + Laplacian": {inputs: {core: core_lk_pf_laplacian.yaml}}
  "full: LK + PF + Laplacian + LM + anchor (defaults)": {}
  "the paper's configuration (triangle sum, eq. 4, previous frame; no anchor, occlusion handling or fold constraint)":
    set: [capture/anchor.variant=none, capture/lm.occlusion=0, capture/lm.fold_free=false,
          capture/mesh.min_triangle_area=0, capture/lm.data_term=triangle_sum, capture/lm.smoothness=eq4,
          capture/lm.lam=10, capture/lm.reference=previous]
  "no landmark anchor in the tracking (pure tracking; the monitor still checks the landmark fit)":
    set: [capture/lm.anchor_weight=0]
  "no landmark fit at all (pure tracking, unchecked)": {set: [capture/anchor.variant=none]}
  "landmark anchor on every 2nd frame": {set: [capture/anchor.every=2]}
  "landmark anchor posed on the previous fit": {set: [capture/anchor.start=previous]}
  "landmark anchor at full weight however crisp the image": {set: [capture/lm.anchor_full_at=0]}
  "landmark anchor's contour at full confidence": {set: [capture/anchor.contour_confidence=1]}
  "landmark anchor's contour kept to 15° of head turn": {set: [capture/anchor.turn_scale=0.15]}
  "no occlusion handling (least squares)": {set: [capture/lm.occlusion=0]}
  "LM occlusion width": {grid: {capture/lm.occlusion: [1, 2]}}
  "no fold constraint": {set: [capture/lm.fold_free=false]}
  "LM reference: keyframes": {set: [capture/lm.reference=keyframes]}
  "LM shading: one gain and bias per frame": {set: [capture/lm.shading=global]}
  "LM shading: each frame's fit on its own (the previous frame's does not stand in for covered pixels)":
    set: [capture/lm.shading_inertia=0]
  "LM data: triangle sum (the paper)": {set: [capture/lm.data_term=triangle_sum]}
  "LM data: normalised": {set: [capture/lm.data_term=normalised]}
  "LM smoothness: umbrella on frame motion, λ = 10": {set: [capture/lm.smoothness=vector, capture/lm.lam=10]}
  "LM smoothness: eq. 4 as written, λ = 10": {set: [capture/lm.smoothness=eq4, capture/lm.lam=10]}
  "LM smoothness weight fixed (λ = 3 however noisy the image)": {set: [capture/lm.lam_at=0]}
  "LM": {grid: {capture/lm.lam: [0, 0.1, 1, 10, 30]}}
  "LM boundary shape (0: the boundary only smooth from frame to frame)": {grid: {capture/lm.boundary_shape: [0, 2]}}
  "LM reference: previous frame (the paper)": {set: [capture/lm.reference=previous]}
  "LM reference: previous + first": {set: [capture/lm.reference=both]}
  "LM start": {grid: {capture/lm.initial_guess: [zero, previous_velocity]}}
  "PF": {grid: {capture/pf.particles: [25, 50, 400]}}
  "LK convergence threshold, px": {grid: {capture/lk.epsilon: [0.01]}}
  "mesh": {grid: {capture/mesh.vertices: [150, 600]}}
  "LM smoothness free on affine motion only (a head turn's parallax not left free)":
    set: [capture/lm.parallax=0]
  "LM smoothness as stiff under a hand as elsewhere (covered vertices bend freely)":
    set: [capture/lm.covered_stiffness=0]
  "no landmark fusion (the mesh as tracked, its first frame's landmark error kept; real clips)":
    inputs: {fusion: 0}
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
    tracked frames: frames
    visible vertex median px: visible_vertex_error_px.median
    visible vertex p95 px: visible_vertex_error_px.p95
    hidden vertex median px: hidden_vertex_error_px.median
    covered vertices median px 10 frames after the hand: occlusion_recovery.median_px_10_frames_after
    covered vertices p95 px 10 frames after the hand: occlusion_recovery.p95_px_10_frames_after
    real NME mean: nme.mean
    real NME worst valid frame: nme.max
    real valid share: valid_share
    folded valid frames: folded_valid_frames
  over_time: per_frame_median_px
  histogram: vertex_error_histogram
