"""Retargeting: speed of every per-frame piece, and Deform3D's accuracy on the Surrey Face Model.

Speed (one core, BLAS limited to one thread; medians and 95th percentiles):

* RBF training (multiquadric, per-centre widths, affine term) on the 44
  feature points and on all ~300 vertices of a capture mesh (the two
  correspondence variants), 2D; building the whole rig onto the cartoon.
* Render2D's per-frame work on the 512x512 default cartoon: the transfer of
  one frame's expression, the piecewise-affine warp and the head's similarity.
* Deform3D on the default stylised head with 5,000 vertices driven by a
  300-vertex capture mesh: the one-off factorisation, then per frame.

Accuracy (``--sfm``, needs ``../shared/data``): a 3D capture of each of the
Surrey Face Model's six expressions (294 points: the 44 feature points and
250 mesh vertices), retargeted onto the SFM mean face and deformed by
Deform3D; error of every face vertex against the true expression (mm), per
expression, and for each retargeting variant with the six pooled.

    python benchmarks/bench_retarget.py --sfm --json benchmarks/results/retarget.json
"""

from __future__ import annotations

import argparse
import time
from functools import partial
from pathlib import Path

import numpy as np
from nodeflow_capture.capture.meshing import build_mesh
from nodeflow_capture.io.landmarks import read_landmarks
from nodeflow_capture.markup import load_markup
from nodeflow_capture.retarget.rbf import MultiquadricRBF
from nodeflow_capture.retarget.rig import build_rig
from nodeflow_capture.retarget.shell import ShellDeformer
from nodeflow_capture.retarget.similarity import apply
from nodeflow_capture.retarget.surface import SurfacePoints
from nodeflow_capture.retarget.targets import Target3D, load_target2d, load_target3d
from nodeflow_capture.retarget.warp2d import PiecewiseAffineWarp
from nodeflow_capture.shared_data import shared_data_dir
from results_io import RESULTS, markdown_table, write_doc_tables, write_results
from scipy.spatial import Delaunay

from nodeflow.threads import limit_threads

RESULTS_JSON = RESULTS / "retarget.json"
ASTRONAUT = Path(__file__).resolve().parents[1] / "nodes" / "data" / "astronaut_68.json"
MARKUP = load_markup("capture44")


def _times(fn, repeats: int) -> dict:
    ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ms.append(1000 * (time.perf_counter() - t0))
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)), "n": repeats}


def _expression(vertices: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    centre = vertices.mean(axis=0)
    below = np.clip((vertices[:, 1] - centre[1]) / 60.0, 0, None)
    turn = np.array([[np.cos(0.05), -np.sin(0.05)], [np.sin(0.05), np.cos(0.05)]])
    return (vertices - centre) @ turn.T + centre + [3.0, 1.0] + np.column_stack(
        [np.zeros(len(vertices)), 5.0 * below**2]) + rng.normal(0, 0.05, vertices.shape)


def speed(rng: np.random.Generator) -> dict:
    results = {}
    source = build_mesh(MARKUP.select(read_landmarks(ASTRONAUT)), MARKUP, 300)
    frame = _expression(source.vertices.astype(np.float64), rng)
    features = source.vertices[source.feature_index].astype(np.float64)
    for name, centres in (("rbf_fit_44_centres", features), ("rbf_fit_300_centres", source.vertices)):
        values = centres * 1.1 + rng.normal(0, 3, centres.shape)
        results[name] = _times(partial(MultiquadricRBF.fit, centres, values), 30)
    cartoon = load_target2d(MARKUP)
    rig_args = (source.vertices, source.triangles, source.feature_index, MARKUP.stable)
    results["rig_build_cartoon"] = _times(lambda: build_rig(*rig_args, cartoon), 20)
    rig = build_rig(*rig_args, cartoon)
    warp = PiecewiseAffineWarp(cartoon.image, rig.rest, rig.triangles)
    points, head = rig.transfer(frame)
    results["transfer_per_frame"] = _times(lambda: rig.transfer(frame), 200)
    results["render2d_warp_512x512"] = {**_times(lambda: warp.render(points), 200),
                                        "vertices": len(points), "triangles": len(rig.triangles)}

    def render2d() -> None:
        import cv2

        image = warp.render(rig.transfer(frame)[0])
        cv2.warpAffine(image, head[:2], (512, 512), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

    results["render2d_per_frame_512x512"] = _times(render2d, 200)
    head_target = load_target3d(MARKUP, vertices=5000)
    rig3d = build_rig(*rig_args, head_target)
    t0 = time.perf_counter()
    deformer = ShellDeformer(head_target.vertices, head_target.triangles, rig3d.surface)
    factor_ms = 1000 * (time.perf_counter() - t0)
    points3d, _ = rig3d.transfer(frame)
    u = points3d - rig3d.rest
    results["deform3d_per_frame"] = {**_times(lambda: deformer.deform(u), 200),
                                     "target_vertices": len(head_target.vertices),
                                     "driving_points": len(rig3d.rest), "factorisation_ms": factor_ms}
    return results


VARIANTS = {
    "default": ({}, {}),
    "RBF without the affine term": ({"affine": False}, {}),
    "correspondence: every vertex": ({"correspondence": "vertices"}, {}),
    "displacement: local Jacobian": ({"displacement": "local"}, {}),
    "head motion not separated (raw)": ({"head_mode": "raw"}, {}),
    "driving: 44 feature points only": ({}, {"driving": "features"}),
    "stretching only (k_b = 0)": ({}, {"bend": 0.0}),
    "bending only (k_s = 0)": ({}, {"stretch": 0.0}),
}


def sfm_accuracy(data: Path) -> dict:
    """Per expression (default) and per variant (all six expressions pooled): error against the truth, mm."""
    sfm = np.load(data / "models3d" / "sfm" / "sfm_3448.npz")
    v = sfm["mean_vertices"].astype(np.float64)
    f = sfm["triangles"].astype(np.int64)
    ids = sfm["ibug_vertex"]
    target = Target3D(v, f, MARKUP.select(v[ids], np.float64), None, "sfm")
    inner = Delaunay(target.landmarks[:, :2]).find_simplex(v[:, :2]) >= 0
    free = np.setdiff1d(np.flatnonzero(inner), ids)
    pick = np.random.default_rng(0).choice(free, 250, replace=False)
    source = np.vstack([target.landmarks, v[pick]])
    triangles = Delaunay(source[:, :2]).simplices
    expressions = list(zip(sfm["blendshape_names"], sfm["blendshapes"].astype(np.float64), strict=True))
    out: dict = {"expressions": {}, "variants": {}}
    for label, (rig_args, shell_args) in VARIANTS.items():
        rig = build_rig(source, triangles, np.arange(44), MARKUP.stable, target, camera_frame=False,
                        **rig_args)
        driving = rig.surface
        if shell_args.get("driving") == "features":
            driving = SurfacePoints(driving.triangle[:44], driving.barycentric[:44])
        deformer = ShellDeformer(v, f, driving, shell_args.get("stretch", 1.0), shell_args.get("bend", 1.0))
        keep = slice(None) if driving is rig.surface else slice(0, 44)
        pooled = []
        for name, delta in expressions:
            frame = np.vstack([MARKUP.select((v + delta)[ids], np.float64), (v + delta)[pick]])
            points, head = rig.transfer(frame)
            result = apply(head, deformer.deform((points - rig.rest)[keep]))
            error = np.linalg.norm(result - (v + delta), axis=1)[inner]
            pooled.append(error)
            if label == "default":
                size = np.linalg.norm(delta, axis=1)[inner]
                out["expressions"][str(name)] = {
                    "error_median_mm": float(np.median(error)),
                    "error_p95_mm": float(np.percentile(error, 95)),
                    "displacement_median_mm": float(np.median(size)),
                    "displacement_p95_mm": float(np.percentile(size, 95)), "vertices": int(inner.sum())}
        pooled = np.concatenate(pooled)
        out["variants"][label] = {"error_median_mm": float(np.median(pooled)),
                                  "error_p95_mm": float(np.percentile(pooled, 95))}
    return out


def pose3d_leak(data: Path | None) -> dict:
    """Expression leaked into the cartoon by head turns, ``separate`` against ``pose3d`` (cartoon px).

    A face seen by a 640x480 camera (f 800 px) turning up to 15° and moving 5 mm
    (StereoMotion, 14 frames of 40), its capture mesh (300 vertices) mapped onto
    the cartoon: with no expression any motion of the cartoon's mesh is leak;
    with the expressions, the error is against the same expressions without
    head motion. The generated head, and with ``data`` the Surrey Face Model.
    """
    from nodeflow_capture.face_images import load_face
    from nodeflow_capture.geometry import project
    from nodeflow_capture.stereo.render import rasterise
    from nodeflow_capture.stereo.synthetic import (
        StereoMotion,
        StereoScene,
        StereoTruth,
        default_face,
        rig_calibration,
        surrey_face,
    )

    photo, photo_landmarks = load_face("astronaut", None)
    faces = {"the generated head (the generic face's own shape)": (default_face(photo, photo_landmarks,
                                                                                 vertices=3000), 0.0)}
    if data is not None:
        sfm = surrey_face(str(data / "models3d" / "sfm" / "sfm_3448.npz"), photo, photo_landmarks)
        faces["the Surrey Face Model (another shape)"] = (sfm, 0.0)
        faces["the Surrey Face Model, with its expressions (against the same expressions without head "
              "motion)"] = (sfm, 1.0)
    calibration = rig_calibration(640, 480, 800, 80)
    cartoon = load_target2d(MARKUP)
    out = {}
    for label, (face, expression) in faces.items():
        turning = StereoScene(face, StereoMotion(40, expression, head_deg=15, head_mm=5), calibration)
        still = StereoScene(face, StereoMotion(40, expression, head_deg=0, head_mm=0), calibration)
        fragments = rasterise(calibration.K1, turning.camera_vertices(0), face.triangles, (640, 480))
        marks = project(calibration.K1, turning.camera_vertices(0)[face.landmark_vertex])
        mesh = build_mesh(MARKUP.select(marks), MARKUP, 300)
        out[label] = {}
        for mode in ("separate", "pose3d"):
            rig = build_rig(mesh.vertices, mesh.triangles, mesh.feature_index, MARKUP.stable, cartoon,
                            head_mode=mode, image_size=(640, 480), focal=800.0)
            errors = []
            for t in range(0, 40, 3):
                moved = rig.transfer(StereoTruth(turning, fragments, t).map(mesh.vertices))[0]
                expected = (rig.transfer(StereoTruth(still, fragments, t).map(mesh.vertices))[0]
                            if expression else rig.rest)
                errors.append(np.linalg.norm(moved - expected, axis=1))
            errors = np.concatenate(errors)
            errors = errors[np.isfinite(errors)]  # vertices the surface map leaves undefined
            out[label][mode] = {"median_px": float(np.median(errors)),
                                "p95_px": float(np.percentile(errors, 95))}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--sfm", action="store_true", help="Deform3D accuracy on the Surrey Face Model")
    parser.add_argument("--docs", action="store_true",
                        help=f"with --sfm: also write {RESULTS_JSON.name} and its tables in docs/")
    args = parser.parse_args()
    if args.docs and not args.sfm:
        parser.error("--docs needs --sfm (the docs hold the speed and the accuracy tables)")
    with limit_threads(1):
        results = speed(np.random.default_rng(0))
    for name, r in results.items():
        print(f"{name:28} median {r['median_ms']:7.2f} ms   p95 {r['p95_ms']:7.2f} ms")
    print(f"deform3d factorisation       {results['deform3d_per_frame']['factorisation_ms']:7.1f} ms (once)")
    if args.sfm:
        data = shared_data_dir()
        if data is None:
            raise SystemExit("--sfm needs the shared data (NODEFLOW_DATA or ../shared/data)")
        with limit_threads(1):
            results["sfm_expressions"] = sfm_accuracy(data)
            results["pose3d_leak"] = pose3d_leak(data)
        for name, r in results["sfm_expressions"]["expressions"].items():
            print(f"SFM {name:10} error median {r['error_median_mm']:.3f} mm  "
                  f"p95 {r['error_p95_mm']:.3f} mm   (expression median "
                  f"{r['displacement_median_mm']:.2f} mm, p95 {r['displacement_p95_mm']:.2f})")
        for name, r in results["sfm_expressions"]["variants"].items():
            print(f"SFM variant {name:34} error median {r['error_median_mm']:.3f} mm  "
                  f"p95 {r['error_p95_mm']:.3f} mm (six expressions pooled)")
    write_results(args.json or (RESULTS_JSON if args.docs else None), results)
    if args.docs:
        write_doc_tables(doc_tables(results))


SPEED_ROWS = {"rbf_fit_44_centres": "RBF training, 44 feature points",
              "rbf_fit_300_centres": "RBF training, every vertex of a 300-vertex mesh",
              "rig_build_cartoon": "the whole rig onto the cartoon (RBF, mapping, scale), once",
              "transfer_per_frame": "transfer of one frame's expression",
              "render2d_warp_512x512": "piecewise-affine warp, 512x512 cartoon",
              "render2d_per_frame_512x512": "Render2D per frame, 512x512: transfer + warp + head similarity",
              "deform3d_per_frame": "Deform3D per frame, 5,146-vertex head, 300 driving points"}


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """This benchmark's tables in docs/ (see results_io): speed, and accuracy per expression and variant."""
    rows = [[label, f"{results[key]['median_ms']:.2f}", f"{results[key]['p95_ms']:.2f}"]
            for key, label in SPEED_ROWS.items()]
    rows.append(["Deform3D factorisation (response matrix), once",
                 f"{results['deform3d_per_frame']['factorisation_ms']:.0f}", ""])
    sfm = results["sfm_expressions"]
    expressions = [[name, f"{r['error_median_mm']:.2f}", f"{r['error_p95_mm']:.2f}",
                    f"{r['displacement_median_mm']:.2f}", f"{r['displacement_p95_mm']:.2f}"]
                   for name, r in sfm["expressions"].items()]
    variants = [[name, f"{r['error_median_mm']:.3f}", f"{r['error_p95_mm']:.3f}"]
                for name, r in sfm["variants"].items()]
    leak = [[label, *(f"{r[m]['median_px']:.2f} / {r[m]['p95_px']:.1f}" for m in ("separate", "pose3d"))]
            for label, r in results["pose3d_leak"].items()]
    return {"retarget_pose3d": ("accuracy.md", markdown_table(
                ["face geometry", "`separate` (image similarity)", "`pose3d`"], leak)),
            "retarget_speed": ("performance.md", markdown_table(["piece", "ms median", "ms p95"], rows)),
            "retarget_expressions": ("accuracy.md", markdown_table(
                ["expression", "error median", "error p95", "expression's motion median", "p95"],
                expressions)),
            "retarget_variants": ("accuracy.md", markdown_table(["variant", "error median", "error p95"],
                                                                variants))}


if __name__ == "__main__":
    main()
