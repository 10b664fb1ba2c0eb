"""Accuracy ablations of the monocular capture on synthetic clips with exact ground truth.

Every variant (a capture core and parameter overrides) runs on every clip
(120 frames, 640x480, face 250 px tall, true first-frame points given):
the astronaut, the astronaut with a fast mouth open/close, and two photos
of ``faces68`` when the shared data is there. Prints a table, writes JSON and
Markdown.

    python benchmarks/bench_capture.py --json benchmarks/results/capture_ablation.json
"""

from __future__ import annotations

import argparse
import json
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from nodeflow.graph import load_graph
from nodeflow.runs import run_graph
from nodes.shared_data import shared_data_dir

GRAPH = Path(__file__).resolve().parents[1] / "graphs" / "ablations" / "synthetic.yaml"
CHAIN = ("lk", "pf", "guess", "lm", "lkv")

VARIANTS: dict[str, tuple[str, list[str]]] = {
    "baseline: LK on every vertex": ("core_lk_vertices.yaml", []),
    "LK + Laplacian": ("core_lk_laplacian.yaml", []),
    "LK + PF + Laplacian": ("core_lk_pf_laplacian.yaml", []),
    "full: LK + PF + Laplacian + LM (defaults)": ("../capture_core.yaml", []),
    "LM data: triangle sum (paper)": ("../capture_core.yaml", ["capture/lm.data_term=triangle_sum"]),
    "LM data: normalised": ("../capture_core.yaml", ["capture/lm.data_term=normalised"]),
    "LM smoothness: eq. 4 as written, λ = 10": ("../capture_core.yaml",
                                                ["capture/lm.smoothness=eq4", "capture/lm.lam=10"]),
    "LM smoothness: umbrella on frame motion, λ = 10": (
        "../capture_core.yaml", ["capture/lm.smoothness=vector", "capture/lm.lam=10"]),
    "LM λ = 0": ("../capture_core.yaml", ["capture/lm.lam=0"]),
    "LM λ = 0.1": ("../capture_core.yaml", ["capture/lm.lam=0.1"]),
    "LM λ = 1": ("../capture_core.yaml", ["capture/lm.lam=1"]),
    "LM λ = 10": ("../capture_core.yaml", ["capture/lm.lam=10"]),
    "LM λ = 30": ("../capture_core.yaml", ["capture/lm.lam=30"]),
    "LM reference: previous frame (paper)": ("../capture_core.yaml", ["capture/lm.reference=previous"]),
    "LM reference: both": ("../capture_core.yaml", ["capture/lm.reference=both"]),
    "LM start: zero motion": ("../capture_core.yaml", ["capture/lm.initial_guess=zero"]),
    "LM start: previous velocity": ("../capture_core.yaml", ["capture/lm.initial_guess=previous_velocity"]),
    "PF particles = 25": ("../capture_core.yaml", ["capture/pf.particles=25"]),
    "PF particles = 400": ("../capture_core.yaml", ["capture/pf.particles=400"]),
    "mesh ≈ 150 vertices": ("../capture_core.yaml", ["capture/mesh.vertices=150"]),
    "mesh ≈ 600 vertices": ("../capture_core.yaml", ["capture/mesh.vertices=600"]),
}


def clips(frames: int) -> dict[str, dict]:
    out = {"astronaut": {"frames": frames},
           "astronaut, fast mouth": {"frames": frames, "fast_mouth": True}}
    data = shared_data_dir()
    if data is not None:
        for sub in ("helen", "afw"):
            image = sorted((data / "faces68" / "train" / sub).glob("*.jpg"))[3]
            out[f"faces68 {sub}/{image.stem}"] = {"frames": frames, "image": str(image)}
    return out


def run_one(job: tuple[str, str, list[str], str, dict]) -> dict:
    variant, core, overrides, clip, inputs = job
    with tempfile.TemporaryDirectory() as out:
        graph = load_graph(GRAPH, {"core": core, **inputs}, overrides, out)
        outcome = run_graph(graph, out, progress=False)
        if outcome.status != "ok":
            return {"variant": variant, "clip": clip, "error": outcome.error}
        metrics = json.loads((Path(out) / "metrics.json").read_text())
    nodes = outcome.profiler.summary()["nodes"]
    chain = {n.split("/")[-1]: s["mean_ms"] for n, s in nodes.items() if n.split("/")[-1] in CHAIN}
    metrics.pop("per_frame_median_px", None)
    return {"variant": variant, "clip": clip, **metrics, "ms_per_frame": chain,
            "chain_ms": float(sum(chain.values()))}


def markdown(rows: list[dict]) -> str:
    head = ("| variant | vertex median px | vertex p95 px | far-vertex median | far-vertex p95 | "
            "feature median | last / frame 10 | late / early | jitter px | valid frames | chain ms |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for variant in VARIANTS:
        mine = [r for r in rows if r["variant"] == variant and "error" not in r]
        if not mine:
            continue

        def agg(key: str, sub: str | None = None, rows_: list = mine) -> float:
            return float(np.median([r[key][sub] if sub else r[key] for r in rows_]))

        lines.append(f"| {variant} | {agg('vertex_error_px', 'median'):.3f} | "
                     f"{agg('vertex_error_px', 'p95'):.3f} | {agg('far_vertex_error_px', 'median'):.3f} | "
                     f"{agg('far_vertex_error_px', 'p95'):.3f} | {agg('feature_error_px', 'median'):.3f} | "
                     f"{agg('last_vs_frame10'):.2f} | {agg('drift'):.2f} | {agg('jitter_px'):.3f} | "
                     f"{min(r['frames'] for r in mine)}-{max(r['frames'] for r in mine)} | "
                     f"{agg('chain_ms'):.1f} |")
    return head + "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="*", help="run only variants containing these words")
    parser.add_argument("--json", type=Path, help="write all rows here (and a .md table beside it)")
    args = parser.parse_args()
    variants = {k: v for k, v in VARIANTS.items()
                if not args.only or any(w.lower() in k.lower() for w in args.only)}
    jobs = [(name, core, ov, clip, inputs) for name, (core, ov) in variants.items()
            for clip, inputs in clips(args.frames).items()]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_one, jobs))
    for r in rows:
        if "error" in r:
            print(f"{r['variant']} / {r['clip']}: FAILED {r['error']}")
        else:
            v, f = r["vertex_error_px"], r["far_vertex_error_px"]
            print(f"{r['variant']:<40} {r['clip']:<30} vertex {v['median']:.3f}/{v['p95']:.3f} px  "
                  f"far {f['median']:.3f}/{f['p95']:.3f}  feature {r['feature_error_px']['median']:.3f}  "
                  f"last/f10 {r['last_vs_frame10']:.2f}  drift {r['drift']:.2f}  "
                  f"jitter {r['jitter_px']:.3f}  "
                  f"frames {r['frames']}  chain {r['chain_ms']:.1f} ms")
    table = markdown(rows)
    print("\nmedians over clips:\n" + table)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
        args.json.with_suffix(".md").write_text(table)
        print(f"wrote {args.json} and {args.json.with_suffix('.md')}")


if __name__ == "__main__":
    main()
