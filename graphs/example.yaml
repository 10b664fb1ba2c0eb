# A small graph of the framework's generic nodes: a counter, a scale, a
# running sum fed back through a back edge, a decimator and two writers.
#   nodeflow run graphs/example.yaml -o runs/example --profile
name: example
description: counter -> affine -> running sum (back edge) -> CSV and NPZ
inputs:
  frames: {default: 200, description: number of packets the counter emits}
  gain: {default: 0.5, description: gain of the affine node}
nodes:
  src:
    type: Counter
    params: {count: "${frames}", size: 3}
  scale:
    type: Affine
    params: {gain: "${gain}", offset: 1.0}
    inputs: {x: src.value}
  total:
    type: Add
    inputs:
      a: scale.y
      b: {from: total.out, back_edge: true, initial: [0.0, 0.0, 0.0]}
  sparse:
    type: Every
    params: {k: 10}
    inputs: {x: total.out}
  csv:
    type: CsvWriter
    params: {path: total.csv}
    inputs: {x: total.out}
  npz:
    type: NpzWriter
    params: {path: every10.npz}
    inputs: {x: sparse.y}
outputs:
  total: total.out
