# The monocular capture chain (SPEC §1-2), included by capture2d.yaml and demo.yaml:
# feature points by LK + particle filter, a Delaunay mesh on the first frame,
# the Laplacian initial guess, the Levenberg-Marquardt mesh tracker, and the
# monitor that withholds the mesh once the face is lost.
name: capture_core
description: LK + ParticleFilter + LaplacianInit + LMMeshTracker on one view
inputs:
  vertices: {default: 300, description: approximate mesh vertex count}
  anchor_debias: {default: true, description: "keep the init points' offset from the landmark fit (init points that are the convention: ground truth, corrected points); capture2d sets it false for ASM detections"}
  lam_at: {default: 0.25, description: "LM's smoothness follows the tracking error where it is this (capture/lm.lam_at; 0: a fixed weight, as the stereo graphs set for both views)"}
stream_inputs:
  frame: the frames
  init: first-frame feature points (44, px)
nodes:
  init:
    type: PointsInFrame
    inputs: {init: inputs.init, frame: inputs.frame}
  mesh:
    type: Delaunay
    params: {vertices: "${vertices}"}
    inputs: {points: init.points}
  lk:
    type: LKTracker
    inputs:
      frame: inputs.frame
      prev_frame: inputs.frame@prev
      prev_points: features.points@prev
      init: init.points
  anchor:
    type: LandmarkAnchor
    params: {debias: "${anchor_debias}"}
    inputs: {frame: inputs.frame, points: lk.points, init: init.points}
  pf:
    type: ParticleFilter
    inputs:
      frame: inputs.frame
      measurement: lk.points
      confidence: lk.confidence
      state: pf.state_out@prev
      init: init.points
  guess:
    type: LaplacianInit
    inputs: {mesh: mesh.mesh@latest, points: pf.points, base: lm.vertices@prev,
             visibility: lm.visibility@prev}
  lm:
    type: LMMeshTracker
    params: {lam_at: "${lam_at}"}
    inputs:
      frame: inputs.frame
      mesh: mesh.mesh@latest
      guess: guess.vertices
      prev_frame: inputs.frame@prev
      prev_vertices: lm.vertices@prev
      anchor: anchor.anchor
      anchor_confidence: anchor.confidence
      prev_visibility: lm.visibility@prev
  features:
    type: FeatureVertices
    inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices}
  monitor:
    type: TrackingMonitor
    inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, residual: lm.residual,
             confidence: lk.confidence, anchor: anchor.anchor, anchor_score: anchor.score,
             anchor_confidence: anchor.confidence, anchor_point_scores: anchor.point_scores,
             visibility: lm.visibility}
outputs:
  mesh: mesh.mesh
  vertices: monitor.valid_vertices
  valid: monitor.valid
  lost: monitor.lost
  lost_reason: monitor.reason
  raw_vertices: lm.vertices
  guess: guess.vertices
  feature_points: features.points
  lk_points: lk.points
  confidence: lk.confidence
  pf_points: pf.points
  visibility: lm.visibility
  landmark_fit: anchor.anchor
  landmark_confidence: anchor.confidence
  landmark_fit68: anchor.fit68
  landmark_fit68_confidence: anchor.fit68_confidence
