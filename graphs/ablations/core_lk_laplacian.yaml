# LK on the feature points alone, the other vertices by Laplacian interpolation.
name: core_lk_laplacian
stream_inputs: [frame, init]
nodes:
  mesh: {type: Delaunay, inputs: {points: inputs.init}}
  lk:
    type: LKTracker
    inputs: {frame: inputs.frame, prev_frame: inputs.frame@prev, prev_points: lk.points@prev,
             init: inputs.init}
  guess:
    type: LaplacianInit
    inputs: {mesh: mesh.mesh@latest, points: lk.points, base: guess.vertices@prev}
outputs: {mesh: mesh.mesh, vertices: guess.vertices}
