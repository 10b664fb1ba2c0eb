# LK stabilised by the particle filter, the other vertices by Laplacian interpolation.
name: core_lk_pf_laplacian
stream_inputs: [frame, init]
nodes:
  mesh: {type: Delaunay, inputs: {points: inputs.init}}
  lk:
    type: LKTracker
    inputs: {frame: inputs.frame, prev_frame: inputs.frame@prev, prev_points: pf.points@prev,
             init: inputs.init}
  pf:
    type: ParticleFilter
    inputs: {frame: inputs.frame, measurement: lk.points, confidence: lk.confidence,
             state: pf.state_out@prev, init: inputs.init}
  guess:
    type: LaplacianInit
    inputs: {mesh: mesh.mesh@latest, points: pf.points, base: guess.vertices@prev}
outputs: {mesh: mesh.mesh, vertices: guess.vertices}
