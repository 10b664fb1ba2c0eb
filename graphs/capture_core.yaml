# The monocular capture chain (SPEC §1-2), included by capture2d.yaml and demo.yaml:
# feature points by LK + particle filter, a Delaunay mesh on the first frame,
# the Laplacian initial guess, the Levenberg-Marquardt mesh tracker, and the
# monitor that withholds the mesh once the face is lost.
name: capture_core
description: LK + ParticleFilter + LaplacianInit + LMMeshTracker on one view
inputs:
  vertices: {default: 300, description: approximate mesh vertex count}
stream_inputs:
  frame: the frames
  init: first-frame feature points (44, px)
nodes:
  mesh:
    type: Delaunay
    params: {vertices: "${vertices}"}
    inputs: {points: inputs.init}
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
    inputs: {mesh: mesh.mesh@latest, points: pf.points, base: lm.vertices@prev}
  lm:
    type: LMMeshTracker
    inputs:
      frame: inputs.frame
      mesh: mesh.mesh@latest
      guess: guess.vertices
      prev_frame: inputs.frame@prev
      prev_vertices: lm.vertices@prev
  features:
    type: FeatureVertices
    inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices}
  monitor:
    type: TrackingMonitor
    inputs: {mesh: mesh.mesh@latest, vertices: lm.vertices, residual: lm.residual,
             confidence: lk.confidence}
outputs:
  mesh: mesh.mesh
  vertices: monitor.valid_vertices
  valid: monitor.valid
  lost: monitor.lost
  raw_vertices: lm.vertices
  guess: guess.vertices
  feature_points: features.points
  lk_points: lk.points
  confidence: lk.confidence
  pf_points: pf.points
