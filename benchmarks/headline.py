"""The README's headline figures, from the benchmarks' kept results.

Reads ``benchmarks/results/``: ``real_clips.json`` (bench_real_clips.py),
``real_probes.json`` (bench_real_probes.py), ``capture_sweep/results.json``
(bench_sweep.py), ``capture_speed.json``
(bench_capture_speed.py), ``speed_against.json`` (bench_speed_against.py),
``mediapipe.json`` (bench_mediapipe.py) and
``batch_memory.json`` (bench_batch_memory.py), and writes the table between
the README's ``bench:headline`` markers. The tests rebuild it from the same
files, so a benchmark re-run without this one fails them until it is run too.

    python benchmarks/headline.py
"""

from __future__ import annotations

import json

import numpy as np
from results_io import RESULTS, ROOT, markdown_table, write_doc_tables

FULL = "full: LK + PF + Laplacian + LM + anchor (defaults)"
SPEED_TARGET_MS = 10.0  # issue 14: the capture chain at 640x360, per-frame landmark fit included
SPEED_SET_AGAINST_MS = 7.9  # issue 14: what b28dba6's chain took, without the landmark fit, when it was set


def load_results() -> dict:
    """The results files this table is made of, by name."""
    return {"real": json.loads((RESULTS / "real_clips.json").read_text()),
            "probes": json.loads((RESULTS / "real_probes.json").read_text()),
            "sweep": json.loads((RESULTS / "capture_sweep" / "results.json").read_text()),
            "speed": json.loads((RESULTS / "capture_speed.json").read_text()),
            "against": json.loads((RESULTS / "speed_against.json").read_text()),
            "mediapipe": json.loads((RESULTS / "mediapipe.json").read_text()),
            "memory": json.loads((RESULTS / "batch_memory.json").read_text())}


def _kind_values(sweep: dict, kinds: dict[str, str], kind: str, column: str) -> dict[str, float]:
    """The defaults' ``column`` on each of the sweep's clips of ``kind`` (``kinds``: clip -> kind)."""
    return {r["clip"]: r["values"][column] for r in sweep["runs"] if r["variant"] == FULL
            and r["status"] in ("ok", "done") and kinds[r["clip"]] == kind
            and r["values"].get(column) is not None}


def _kind_median(sweep: dict, kinds: dict[str, str], kind: str, column: str) -> float:
    """The defaults' median of ``column`` over the sweep's clips of ``kind`` (``kinds``: clip -> kind)."""
    values = list(_kind_values(sweep, kinds, kind, column).values())
    return float(np.median(values)) if values else float("nan")


def _probes_row(probes: dict) -> list[str]:
    """The row of the harder copies of the real clips: the moved ones and those with an object."""
    moved = [r for r in probes.values() if r["kind"] == "roll_zoom"]
    covered = [r for r in probes.values() if r["kind"] == "occluder"]
    over = sum(r["valid_over_bound"] for r in covered)
    return ["real clips rolled to 45°, zoomed 0.65–1.4x, or with an object across the mouth (the issue's "
            "bound on a valid frame: 7 % single_face, 12 % carphone)",
            f"rolls and zooms: worst valid frame {100 * max(r['nme']['max'] for r in moved):.2f} %, "
            f"{sum(r['valid_over_bound'] for r in moved)} valid frames over the bound; an object across "
            f"the mouth: **{over} valid frame{'' if over == 1 else 's'} over the bound** (worst "
            f"{100 * max(r['nme']['max'] for r in covered):.0f} %)"]


def doc_tables(results: dict) -> dict[str, tuple[str, str]]:
    """The headline table (see results_io)."""
    rows = []
    clips = results["real"]["clips"]
    for name, clip in clips.items():
        d = clip["variants"]["defaults"]
        if d["nme"]["mean"] is None:
            continue
        rows.append([f"real clip `{name}`, NME of the 44 points against two reference trackers' mean "
                     f"(the 68 landmarks of `landmarks68.csv`)",
                     f"{100 * d['nme']['mean']:.2f} % mean, worst valid frame {100 * d['nme']['max']:.2f} % "
                     f"({100 * clip['landmarks68']['nme_mean']:.2f} %); the trackers disagree by "
                     f"{100 * d['trackers_nme']['mean']:.2f} %"])
    rows.append(_probes_row(results["probes"]))
    from nodeflow.sweep import load_sweep

    sweep = results["sweep"]
    spec = load_sweep(ROOT / "graphs" / "ablations" / f"{sweep['sweep']}_sweep.yaml")
    kinds = {clip: spec.clip_kind(clip) for clip in {r["clip"] for r in sweep["runs"]}}
    folds = sum(c["variants"]["defaults"]["folded_valid_frames"] for c in clips.values())
    folds += sum(int(r["values"].get("folded valid frames") or 0) for r in sweep["runs"]
                 if r["variant"] == FULL)
    rows.append(["valid frames with a folded triangle, the real clips and every synthetic clip of the sweep",
                 str(folds)])
    rows.append(["2D synthetic clips with exact ground truth (median over the sweep's 2D clips)",
                 f"vertex median {_kind_median(sweep, kinds, '2D synthetic', 'vertex median px'):.3f} px, "
                 f"p95 {_kind_median(sweep, kinds, '2D synthetic', 'vertex p95 px'):.2f} px"])
    visible = _kind_median(sweep, kinds, "3D synthetic", "visible vertex median px")
    visible95 = _kind_median(sweep, kinds, "3D synthetic", "visible vertex p95 px")
    medians = _kind_values(sweep, kinds, "3D synthetic", "visible vertex median px")
    p95s = _kind_values(sweep, kinds, "3D synthetic", "visible vertex p95 px")
    missed = sorted(clip for clip in p95s if p95s[clip] > 2.0 or medians.get(clip, 0.0) > 0.5)
    worst = [max(p95s, key=p95s.get)] if p95s else []  # named when every clip meets them
    rows.append([f"3D synthetic (head turns, a hand, light, low resolution) — targets ≤ 0.5 / ≤ 2 px on "
                 f"every clip {'not met' if missed else 'met'}",
                 f"visible vertices {visible:.2f} px median, {visible95:.2f} px p95 (median of the "
                 f"{len(p95s)} clips)" + "".join(f"; {'' if missed else 'the worst, '}"
                                                 f"{clip.removeprefix('3D: ')}: {medians[clip]:.2f} / "
                                                 f"{p95s[clip]:.2f} px" for clip in missed or worst)])
    recovered, recovered95 = (_kind_median(sweep, kinds, "3D synthetic",
                                           f"covered vertices {q} px 10 frames after the hand")
                              for q in ("median", "p95"))
    rows.append([f"3D synthetic hand: the vertices it covered, 10 frames after it left — target within 1 px "
                 f"(their 95th percentile, median of the hand's clips) "
                 f"{'met' if recovered95 <= 1.0 else 'not met'}",
                 f"{recovered:.2f} px median, {recovered95:.2f} px p95" if np.isfinite(recovered)
                 else "not measured: the face was declared lost before the hand left"])
    speed = next(r for name, r in results["speed"].items() if name.startswith("single_face"))
    ms = speed["chain_ms_median"]
    typical = speed["chain_ms_median_of_runs"]
    verdict = ("not met" if ms > SPEED_TARGET_MS else "met" if typical <= SPEED_TARGET_MS
               else "met by the fastest run, not by the median run")
    face_mesh = results["mediapipe"]["runs"]["468 landmarks"]
    rows.append([f"speed, the capture chain at 640x360 with the per-frame landmark fit, one core — target "
                 f"≤ {SPEED_TARGET_MS:.0f} ms {verdict}",
                 f"{ms:.1f} ms a frame (fastest of {speed['runs']} runs; median of the runs "
                 f"{speed['chain_ms_median_of_runs']:.1f}; the machine's reference workload "
                 f"{speed['reference_workload_ms']:.0f} ms); MediaPipe FaceMesh on the same machine "
                 f"{face_mesh['ms_median']:.1f} ms; {against_sentence(results['against'])}"])
    largest = max(results["memory"]["runs"], key=lambda r: r["frames"])
    rows.append([f"batch mode memory, {largest['frames']:,} frames at 640x480",
                 f"{largest['peak_rss_mib']:.0f} MiB peak"])
    return {"headline": ("../README.md", markdown_table(["what", "figure"], rows))}


def against_sentence(against: dict) -> str:
    """The 640x360 chain against the code the target was set by (bench_speed_against.py's results)."""
    clip = next(c for c in against["clips"] if c.startswith("single_face"))
    s = against["clips"][clip]
    allowance = SPEED_TARGET_MS / SPEED_SET_AGAINST_MS
    return (f"against {against['other']}, whose {SPEED_SET_AGAINST_MS} ms the target was set by, alternately "
            f"now ({len(against['pairs'])} pairs): it {s['other_ms'][0]:.1f} ms, this chain "
            f"{s['ratio'][0]:.2f} times it ({s['ratio'][1]:.2f}–{s['ratio'][2]:.2f}; the target allowed "
            f"{allowance:.2f})")


def main() -> None:
    write_doc_tables(doc_tables(load_results()))


if __name__ == "__main__":
    main()
