"""Tables and plots of a sweep's runs (``nodeflow ablate``).

Per run, the figures named in the sweep's ``report.columns`` are read from
the file each run writes (dotted keys into its JSON) and the per-node mean
milliseconds per frame from its ``profile.json`` (sources, which decode or
render the clip, and nodes taken from the cache are left out). Per variant, the median over
its clips. Written: ``results.md`` and ``results.csv`` (per variant and clip,
and per variant), ``results.json``, and the plots ``error_curves.png``
(cumulative distributions of the ``report.histogram``), ``error_over_time.png``
(``report.over_time``, median over clips) and ``time_per_node.png``.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from nodeflow.registry import REGISTRY
from nodeflow.sweep import Sweep


def _dotted(doc: Any, key: str) -> Any:
    for part in key.split("."):
        if not isinstance(doc, dict) or part not in doc:
            return None
        doc = doc[part]
    return doc


def collect(sweep: Sweep, results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per run: labels, status, the report columns, per-node ms and the curve data."""
    report = sweep.spec.report
    rows = []
    for r in results:
        row: dict[str, Any] = {"variant": r.get("variant"), "clip": r.get("clip"), "status": r["status"],
                               "error": r.get("error"), "out_dir": r["out_dir"], "values": {}, "node_ms": {}}
        folder = Path(r["out_dir"])
        if r["status"] in ("ok", "done"):
            try:
                doc = json.loads((folder / report.file).read_text())
            except (OSError, json.JSONDecodeError) as exc:
                row["status"], row["error"] = "no report", f"{folder / report.file}: {exc}"
                doc = None
            if doc is not None:
                row["values"] = {label: _dotted(doc, key) for label, key in report.columns.items()}
                row["over_time"] = _dotted(doc, report.over_time) if report.over_time else None
                row["histogram"] = _dotted(doc, report.histogram) if report.histogram else None
            try:
                profile = json.loads((folder / "profile.json").read_text())
                frames = max(int(profile["timestamps"]), 1)
                kept = {n: s for n, s in profile["nodes"].items() if not _is_source(s.get("type", ""))}
                row["node_ms"] = {n: s["total_ms"] / frames for n, s in kept.items() if not s.get("cached")}
                row["cached_nodes"] = sum(bool(s.get("cached")) for s in kept.values())
            except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError):
                pass
        rows.append(row)
    return rows


def _is_source(type_name: str) -> bool:
    cls = REGISTRY.get(type_name)
    return cls is not None and cls.is_source


def _median(values: list) -> float:
    vals = [float(v) for v in values if isinstance(v, int | float) and math.isfinite(float(v))]
    return float(np.median(vals)) if vals else float("nan")


def per_variant(sweep: Sweep, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per variant: median over its successful clips of every column and of per-frame node time."""
    out = []
    for variant in sweep.variants():
        mine = [r for r in rows if r["variant"] == variant]
        if not mine:
            continue
        good = [r for r in mine if r["status"] in ("ok", "done")]
        columns = {label: _median([r["values"].get(label) for r in good])
                   for label in sweep.spec.report.columns}
        nodes = sorted({n for r in good for n in r["node_ms"]})
        node_ms = {n: _median([r["node_ms"].get(n) for r in good]) for n in nodes}
        cached = max([r.get("cached_nodes", 0) for r in good], default=0)
        out.append({"variant": variant, "clips": len(mine), "ok": len(good), "values": columns,
                    "node_ms": node_ms, "cached_nodes": cached,
                    "ms_per_frame": float(np.nansum(list(node_ms.values()))) if node_ms else float("nan")})
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return "" if v is None else str(v)


def kind_tables(sweep: Sweep, rows: list[dict[str, Any]]) -> list[tuple[str, list[str], str]]:
    """Per clip kind: ``(kind, its clips, its Markdown table)``, medians over that kind's clips.

    The columns are the report's that some run of the kind has, then ms / frame, the
    nodes taken from the cache and the clips that succeeded.
    """
    kinds: dict[str, list[str]] = {}
    for clip in sweep.clips():
        kinds.setdefault(sweep.clip_kind(clip), []).append(clip)
    out = []
    for kind, clips in kinds.items():
        table = per_variant(sweep, [r for r in rows if r["clip"] in clips])
        labels = [k for k in sweep.spec.report.columns
                  if any(not math.isnan(t["values"][k]) for t in table)]
        lines = ["| variant | " + " | ".join(labels) + " | ms / frame | nodes from cache | clips ok |",
                 "|" + "---|" * (len(labels) + 4)]
        for s in table:
            lines.append(f"| {s['variant']} | " + " | ".join(_fmt(s["values"][k]) for k in labels)
                         + f" | {_fmt(s['ms_per_frame'])} | {s['cached_nodes']} | {s['ok']} / {s['clips']} |")
        out.append((kind, clips, "\n".join(lines)))
    return out


def markdown(sweep: Sweep, rows: list[dict[str, Any]]) -> str:
    """The report page: one table per clip kind (:func:`kind_tables`), then what is not in them."""
    lines = [f"# {sweep.spec.sweep}", "",
             f"Medians over the clips of each kind; base graph `{sweep.spec.graph}`; ms / frame: the nodes "
             "that ran (sources left out; nodes taken from the batch cache count nothing).", ""]
    tables = kind_tables(sweep, rows)
    for kind, clips, table in tables:
        if len(tables) > 1:
            lines += [f"## {kind}: {', '.join(clips)}", ""]
        lines += [table, ""]
    failed = [r for r in rows if r["status"] not in ("ok", "done")]
    absent = sweep.not_applicable()
    if failed or sweep.skipped or absent:
        lines += ["Not in the tables:"]
        lines += [f"* {r['variant']} / {r['clip']}: {r['status']} — {r['error']}" for r in failed]
        lines += [f"* clip {name}: skipped — {why}" for name, why in sweep.skipped.items()]
        lines += [f"* {v} / {c}: not applicable — {why}" for (v, c), why in absent.items()]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, sweep: Sweep, rows: list[dict[str, Any]]) -> None:
    labels = list(sweep.spec.report.columns)
    nodes = sorted({n for r in rows for n in r["node_ms"]})
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["variant", "clip", "status", *labels, *(f"ms {n}" for n in nodes), "error"])
        for r in rows:
            w.writerow([r["variant"], r["clip"], r["status"], *(_fmt(r["values"].get(k)) for k in labels),
                        *(_fmt(r["node_ms"].get(n)) for n in nodes), r["error"] or ""])


def _save(fig: Any, ax: Any, path: Path) -> Path:
    """Grid, legend beside the axes, tight layout; written to ``path`` and closed."""
    import matplotlib.pyplot as plt

    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plots(out: Path, sweep: Sweep, rows: list[dict[str, Any]], summary: list[dict[str, Any]]) -> list[Path]:
    """The three PNGs; a plot whose data the runs do not have is not drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    good = [r for r in rows if r["status"] in ("ok", "done")]
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(summary), 2)))
    styles = {s["variant"]: {"color": colours[i], "ls": ("-", "--", ":")[i % 3]}
              for i, s in enumerate(summary)}
    if any(r.get("histogram") for r in good):
        fig, ax = plt.subplots(figsize=(10, 4.8), dpi=110)
        top = 0.0
        for s in summary:
            hists = [r["histogram"] for r in good if r["variant"] == s["variant"] and r.get("histogram")]
            if not hists:
                continue
            edges = np.asarray(hists[0]["edges"], np.float64)
            counts = np.sum([np.asarray(h["counts"], np.float64) for h in hists
                             if len(h["counts"]) == len(edges) - 1], axis=0)
            share = np.cumsum(counts) / max(counts.sum(), 1)
            ax.plot(edges[1:], share, label=s["variant"], lw=1.2, **styles[s["variant"]])
            top = max(top, float(edges[1:][min(np.searchsorted(share, 0.999), len(share) - 1)]))
        ax.set_xscale("log")
        ax.set(xlim=(None, top or None), ylim=(0, 1), xlabel=sweep.spec.report.histogram,
               ylabel="share of values", title=f"{sweep.spec.sweep}: cumulative error")
        written.append(_save(fig, ax, out / "error_curves.png"))
    if any(r.get("over_time") for r in good):
        fig, ax = plt.subplots(figsize=(10, 4.8), dpi=110)
        for s in summary:
            series = [np.asarray(r["over_time"], np.float64) for r in good
                      if r["variant"] == s["variant"] and r.get("over_time")]
            if series:
                n = min(len(x) for x in series)
                ax.plot(np.median(np.stack([x[:n] for x in series]), axis=0), label=s["variant"], lw=1.0,
                        **styles[s["variant"]])
        ax.set(xlabel="frame", ylabel=sweep.spec.report.over_time,
               title=f"{sweep.spec.sweep}: error over time")
        ax.set_yscale("log")
        written.append(_save(fig, ax, out / "error_over_time.png"))
    nodes = sorted({n for s in summary for n in s["node_ms"]})
    if nodes:
        fig, ax = plt.subplots(figsize=(7, 0.35 * len(summary) + 1.5), dpi=110)
        left = np.zeros(len(summary))
        for n in nodes:
            ms = np.array([s["node_ms"].get(n, 0.0) for s in summary])
            ms = np.nan_to_num(ms)
            ax.barh(range(len(summary)), ms, left=left, label=n)
            left += ms
        ax.set_yticks(range(len(summary)), [s["variant"] for s in summary], fontsize=6)
        ax.invert_yaxis()
        ax.set(xlabel="ms per frame (median over clips)", title=f"{sweep.spec.sweep}: time per node")
        ax.legend(fontsize=6, loc="lower right", ncol=2)
        fig.tight_layout()
        written.append(out / "time_per_node.png")
        fig.savefig(written[-1])
        plt.close(fig)
    return written


def write_report(out: Path, sweep: Sweep, results: list[dict[str, Any]]) -> list[Path]:
    """Everything above into ``out``; returns the files written."""
    rows = collect(sweep, results)
    summary = per_variant(sweep, rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.md").write_text(markdown(sweep, rows))
    write_csv(out / "results.csv", sweep, rows)
    slim = [{k: v for k, v in r.items() if k not in ("histogram", "over_time")} for r in rows]
    (out / "results.json").write_text(json.dumps({"sweep": sweep.spec.sweep, "variants": summary,
                                                  "runs": slim, "skipped": sweep.skipped,
                                                  "tables": {kind: table for kind, _, table
                                                             in kind_tables(sweep, rows)}},
                                                 indent=1))
    return [out / "results.md", out / "results.csv", out / "results.json", *plots(out, sweep, rows, summary)]
