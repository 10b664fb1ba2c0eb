"""Per-node timing: calls, mean / p50 / p90 ms, share of run time, drops, cache hits."""

from __future__ import annotations

import json
import time
from array import array
from pathlib import Path
from typing import Any

import numpy as np


class NodeStats:
    """Timings of one node. Samples are per-frame durations in nanoseconds.

    A vectorised batch call over ``n`` frames adds one sample (its per-frame
    average) and ``n`` frames, so ``mean_ms`` stays per frame and honest.
    """

    __slots__ = ("cached", "dropped", "frames", "node_type", "samples", "total_ns", "vectorised")

    def __init__(self, node_type: str):
        self.node_type = node_type
        self.samples = array("q")
        self.frames = 0
        self.total_ns = 0
        self.dropped = 0
        self.cached = False
        self.vectorised = False

    def add(self, duration_ns: int, frames: int = 1) -> None:
        self.samples.append(duration_ns // max(frames, 1))
        self.frames += frames
        self.total_ns += duration_ns

    def summary(self, run_ns: int) -> dict[str, Any]:
        if self.samples:
            p50, p90 = np.percentile(np.frombuffer(self.samples, dtype=np.int64), [50, 90]) / 1e6
        else:
            p50 = p90 = 0.0
        return {
            "type": self.node_type,
            "calls": self.frames,
            "mean_ms": self.total_ns / self.frames / 1e6 if self.frames else 0.0,
            "p50_ms": float(p50),
            "p90_ms": float(p90),
            "total_ms": self.total_ns / 1e6,
            "share": self.total_ns / run_ns if run_ns else 0.0,
            "dropped": self.dropped,
            "cached": self.cached,
            "vectorised": self.vectorised,
        }


class Profiler:
    """Collects :class:`NodeStats` for a run and the wall time per timestamp."""

    def __init__(self, mode: str):
        self.mode = mode
        self.nodes: dict[str, NodeStats] = {}
        self.frame_samples = array("q")
        self.timestamps: int | None = None
        self.started_ns = time.perf_counter_ns()
        self.ended_ns: int | None = None

    def node(self, node_id: str, node_type: str) -> NodeStats:
        stats = self.nodes.get(node_id)
        if stats is None:
            stats = self.nodes[node_id] = NodeStats(node_type)
        return stats

    def finish(self) -> None:
        self.ended_ns = time.perf_counter_ns()

    def summary(self) -> dict[str, Any]:
        run_ns = (self.ended_ns or time.perf_counter_ns()) - self.started_ns
        frames = np.frombuffer(self.frame_samples, dtype=np.int64) / 1e6
        per_frame = (
            {"mean": float(frames.mean()), "p50": float(np.median(frames)),
             "p90": float(np.percentile(frames, 90))}
            if frames.size else {}
        )
        return {
            "mode": self.mode,
            "wall_s": run_ns / 1e9,
            "timestamps": int(frames.size) if frames.size else self.timestamps,
            "per_timestamp_ms": per_frame,
            "nodes": {nid: s.summary(run_ns) for nid, s in self.nodes.items()},
        }

    def table(self) -> str:
        """The summary as an aligned text table, slowest node first."""
        s = self.summary()
        rows = sorted(s["nodes"].items(), key=lambda kv: -kv[1]["total_ms"])
        width = max([len("node")] + [len(n) for n, _ in rows])
        lines = [f"{'node':<{width}}  {'type':<18} {'calls':>7} {'mean ms':>9} {'p50 ms':>9} "
                 f"{'p90 ms':>9} {'share':>6} {'dropped':>7}  note"]
        for nid, r in rows:
            note = "cache" if r["cached"] else ("vectorised" if r["vectorised"] else "")
            lines.append(f"{nid:<{width}}  {r['type'][:18]:<18} {r['calls']:>7} {r['mean_ms']:>9.3f} "
                         f"{r['p50_ms']:>9.3f} {r['p90_ms']:>9.3f} {r['share']:>6.1%} "
                         f"{r['dropped']:>7}  {note}")
        lines.append(f"wall time {s['wall_s']:.3f} s ({s['mode']} mode)")
        if s["per_timestamp_ms"]:
            pf = s["per_timestamp_ms"]
            lines.append(f"per timestamp: mean {pf['mean']:.3f} ms, p50 {pf['p50']:.3f} ms, "
                         f"p90 {pf['p90']:.3f} ms")
        return "\n".join(lines)

    def write(self, path: Path) -> None:
        Path(path).write_text(json.dumps(self.summary(), indent=2))
