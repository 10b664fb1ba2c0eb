# Baseline: plain pyramidal LK chained frame to frame on every mesh vertex.
name: core_lk_vertices
stream_inputs: [frame, init]
nodes:
  mesh: {type: Delaunay, inputs: {points: inputs.init}}
  lkv:
    type: LKVertexTracker
    inputs: {frame: inputs.frame, prev_frame: inputs.frame@prev, mesh: mesh.mesh@latest,
             prev_vertices: lkv.vertices@prev}
outputs: {mesh: mesh.mesh, vertices: lkv.vertices}
