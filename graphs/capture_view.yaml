# The monocular tracker on a view whose mesh is given (the stereo pair's right
# view: StereoMatch finds the left mesh there on the first frame), included by
# capture3d.yaml and demo_stereo.yaml: LK + particle filter on the feature
# points, the Laplacian initial guess, the LM mesh tracker, the loss monitor.
name: capture_view
description: LK + ParticleFilter + LaplacianInit + LMMeshTracker on a view with a given mesh
inputs:
  lam_at: {default: 0.25, description: "LM's smoothness follows the tracking error where it is this (capture/lm.lam_at; 0: a fixed weight, as the stereo graphs set for both views)"}
stream_inputs:
  frame: the frames of this view
  mesh: the mesh in this view (first frame)
  init: its feature points (44, px)
nodes:
  lk:
    type: LKTracker
    inputs:
      frame: inputs.frame
      prev_frame: inputs.frame@prev
      prev_points: features.points@prev
      init: inputs.init
  pf:
    type: ParticleFilter
    inputs:
      frame: inputs.frame
      measurement: lk.points
      confidence: lk.confidence
      state: pf.state_out@prev
      init: inputs.init
  guess:
    type: LaplacianInit
    inputs: {mesh: inputs.mesh@latest, points: pf.points, base: lm.vertices@prev}
  lm:
    type: LMMeshTracker
    params: {lam_at: "${lam_at}"}
    inputs:
      frame: inputs.frame
      mesh: inputs.mesh@latest
      guess: guess.vertices
      prev_frame: inputs.frame@prev
      prev_vertices: lm.vertices@prev
  features:
    type: FeatureVertices
    inputs: {mesh: inputs.mesh@latest, vertices: lm.vertices}
  monitor:
    type: TrackingMonitor
    inputs: {mesh: inputs.mesh@latest, vertices: lm.vertices, residual: lm.residual,
             confidence: lk.confidence}
outputs:
  vertices: monitor.valid_vertices
  valid: monitor.valid
  lost: monitor.lost
  raw_vertices: lm.vertices
  feature_points: features.points
  confidence: lk.confidence
