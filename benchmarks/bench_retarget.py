"""Speed of the retargeting pieces that exist so far, printed and written as JSON.

* RBF training (multiquadric, per-centre widths, affine term): on the 44
  feature points and on all ~300 vertices of a capture mesh (the two
  correspondence variants), 2D.
* The piecewise-affine warp of a 512x512 image by a displaced ~300-vertex mesh
  covering most of it (Render2D's per-frame work).

One core (BLAS limited to one thread), medians and 95th percentiles over
repeated runs.

    python benchmarks/bench_retarget.py --json benchmarks/results/retarget.json
"""

from __future__ import annotations

import argparse
import time
from functools import partial
from pathlib import Path

import cv2
import numpy as np
from results_io import write_results
from scipy.spatial import Delaunay
from threadpoolctl import threadpool_limits

from nodes.retarget.rbf import MultiquadricRBF
from nodes.retarget.warp2d import PiecewiseAffineWarp


def _times(fn, repeats: int) -> dict:
    ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ms.append(1000 * (time.perf_counter() - t0))
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)), "n": repeats}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    results = {}
    with threadpool_limits(1):
        for n in (44, 300):
            centres = rng.uniform(0, 400, (n, 2))
            values = centres * 1.1 + rng.normal(0, 3, centres.shape)
            results[f"rbf_fit_{n}_centres"] = _times(partial(MultiquadricRBF.fit, centres, values), 30)
        image = cv2.GaussianBlur((rng.random((512, 512, 3)) * 255).astype(np.uint8), (0, 0), 3)
        t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        points = np.vstack([np.column_stack([256 + 200 * np.cos(t), 256 + 220 * np.sin(t)]),
                            rng.uniform(120, 390, (260, 2))])
        triangles = Delaunay(points).simplices
        warp = PiecewiseAffineWarp(image, points, triangles)
        moved = points + rng.normal(0, 2, points.shape)
        results["warp_512x512"] = {**_times(lambda: warp.render(moved), 100), "vertices": len(points),
                                   "triangles": len(triangles)}
    for name, r in results.items():
        print(f"{name:24} median {r['median_ms']:7.2f} ms   p95 {r['p95_ms']:7.2f} ms")
    write_results(args.json, results)


if __name__ == "__main__":
    main()
