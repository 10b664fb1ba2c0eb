"""SIGTERM like Ctrl-C; a second signal during cleanup still leaves the manifest and whole files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

SLOW = """
nodes:
  src: {type: Counter, params: {count: 100000}}
  slow: {type: Sleep, params: {ms: 2}, inputs: {x: src.value}}
  csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: slow.y}}
  NODE
"""

SLOW_CLOSE = textwrap.dedent("""
    import sys, time
    from nodeflow.cli import main
    from nodeflow.node import Node
    from nodeflow.ports import Array, Input
    from nodeflow.registry import REGISTRY

    class SlowClose(Node):
        x = Input(Array((...,), "float64"))

        def process(self, timestamp, x):
            return None

        def close(self):
            print("closing", flush=True)
            time.sleep(1.5)

    REGISTRY.register(SlowClose)
    sys.exit(main(sys.argv[1:]))
""")


def _start(tmp_path: Path, script: list[str], extra_node: str = "") -> tuple[subprocess.Popen, Path]:
    graph = tmp_path / "g.yaml"
    graph.write_text(SLOW.replace("NODE", extra_node))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, *script, "run", str(graph), "-o", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ | {"PYTHONUNBUFFERED": "1"})
    deadline = time.time() + 30
    partial = out / ".partial.rows.csv"
    while time.time() < deadline and (not partial.exists() or partial.stat().st_size < 200):
        time.sleep(0.05)
    assert partial.exists()
    return proc, out


def _assert_whole(out: Path) -> None:
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["outputs"] == ["rows.csv"]
    rows = (out / "rows.csv").read_text().splitlines()
    assert len(rows) > 2 and [int(r.split(",")[0]) for r in rows[1:]] == list(range(len(rows) - 1))
    assert not list(out.glob(".partial.*")) and not list(out.glob(".spill-*"))


def test_sigterm_ends_the_run_like_ctrl_c(tmp_path):
    proc, out = _start(tmp_path, ["-m", "nodeflow.cli"])
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "interrupted (SIGTERM)" in err and "Traceback" not in err
    _assert_whole(out)


def test_a_second_ctrl_c_during_cleanup_still_leaves_the_manifest(tmp_path):
    script = tmp_path / "slow_close.py"
    script.write_text(SLOW_CLOSE)
    proc, out = _start(tmp_path, [str(script)], "wait: {type: SlowClose, inputs: {x: src.value}}")
    proc.send_signal(signal.SIGINT)
    assert proc.stdout.readline().strip() == "closing"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "finishing the outputs and the manifest first" in err and "Traceback" not in err
    _assert_whole(out)
