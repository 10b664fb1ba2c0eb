"""Runs into folders: manifest, profile, failures, many clips, Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from nodeflow.runs import expand_over, run_graph, run_many

GRAPH = """
    inputs:
      fail_at: {default: 1000}
    nodes:
      src: {type: Counter, params: {count: 20}}
      maybe: {type: FailAt, params: {at: "${fail_at}"}, inputs: {x: src.value}}
      csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: maybe.y}}
    outputs: {y: maybe.y}
"""


def test_run_writes_outputs_manifest_and_profile(load, write, tmp_path):
    out = tmp_path / "out"
    graph = load(write(GRAPH), out_dir=out)
    outcome = run_graph(graph, out, profile_json=True, progress=False)
    assert outcome.status == "ok" and outcome.exit_code == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "ok" and manifest["outputs"] == ["rows.csv"]
    assert manifest["graph"]["nodes"]["maybe"]["params"] == {"at": 1000}
    assert manifest["params"]["src"]["count"] == 20
    assert {"python", "nodeflow", "numpy", "pydantic"} <= set(manifest["versions"])
    profile = json.loads((out / "profile.json").read_text())
    node = profile["nodes"]["maybe"]
    assert node["calls"] == 20 and node["p90_ms"] >= node["p50_ms"] >= 0
    assert {"mean_ms", "share", "dropped"} <= set(node)
    assert len((out / "rows.csv").read_text().splitlines()) == 21


def test_failed_run_keeps_what_was_written(load, write, tmp_path):
    out = tmp_path / "out"
    graph = load(write(GRAPH), inputs={"fail_at": 5}, out_dir=out)
    outcome = run_graph(graph, out, progress=False)
    assert outcome.status == "failed" and outcome.exit_code == 1
    assert "node 'maybe' (FailAt) failed at timestamp 5" in outcome.error
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "timestamp 5" in manifest["error"]
    assert len((out / "rows.csv").read_text().splitlines()) == 1 + 5


def test_many_clips_a_failing_clip_does_not_stop_the_others(write, tmp_path, registry):
    path = write(GRAPH)
    results, code = run_many(path, "fail_at", [1000, 3, 1000], tmp_path / "many",
                             mode="batch", progress=False, registry=registry)
    assert [r.status for r in results] == ["ok", "failed", "ok"]
    assert [r.name for r in results] == ["1000", "3", "1000-2"]
    assert code == 3
    assert "timestamp 3" in results[1].error
    for r in (results[0], results[2]):
        assert len((r.out_dir / "rows.csv").read_text().splitlines()) == 21
    summary = json.loads((tmp_path / "many" / "batch.json").read_text())
    assert [s["status"] for s in summary] == ["ok", "failed", "ok"]


def test_expand_over_globs_and_lists(tmp_path):
    for name in ("b.mp4", "a.mp4"):
        (tmp_path / name).write_text("")
    name, values = expand_over(f"clip={tmp_path}/*.mp4,extra")
    assert name == "clip" and [Path(v).name for v in values[:2]] == ["a.mp4", "b.mp4"]
    assert values[2] == "extra"


def test_ctrl_c_ends_cleanly_and_keeps_outputs(write, tmp_path):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 100000}}
          slow: {type: Sleep, params: {ms: 2}, inputs: {x: src.value}}
          csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: slow.y}}
    """)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "nodeflow.cli", "run", str(path), "-o", str(out),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=os.environ | {"PYTHONUNBUFFERED": "1"})
    deadline = time.time() + 30
    rows = out / "rows.csv"
    while time.time() < deadline and (not rows.exists() or rows.stat().st_size < 200):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    lines = rows.read_text().splitlines()
    assert len(lines) > 2
    values = np.array([float(line.split(",")[1]) for line in lines[1:]])
    np.testing.assert_array_equal(values, np.arange(len(values)))
