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


def test_a_run_failing_at_its_first_timestamp_leaves_only_its_manifest(load, write, tmp_path):
    out = tmp_path / "out"
    graph = load(write(GRAPH), inputs={"fail_at": 0}, out_dir=out)
    outcome = run_graph(graph, out, progress=False)
    assert outcome.status == "failed" and "timestamp 0" in outcome.error
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["manifest.json"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["outputs"] == []
    assert manifest["discarded"] == [{"file": "rows.csv", "reason": "the run failed before its first frame"}]


def test_a_node_failing_to_open_leaves_no_header_only_files(load, write, tmp_path, registry):
    from nodeflow.stdlib import CsvWriter

    class UnopenableWriter(CsvWriter):
        """A writer whose folder cannot be written (it opens after the others: downstream of a step)."""

        def open(self):
            raise PermissionError("no write permission")

    registry.register(UnopenableWriter)
    text = """
        nodes:
          src: {type: Counter, params: {count: 20}}
          csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: src.value}}
          npz: {type: NpzWriter, params: {path: rows.npz}, inputs: {x: src.value}}
          step: {type: FailAt, params: {at: 1000}, inputs: {x: src.value}}
          bad: {type: UnopenableWriter, params: {path: bad.csv}, inputs: {x: step.y}}
    """
    out = tmp_path / "out"
    outcome = run_graph(load(write(text), out_dir=out), out, progress=False)
    assert outcome.status == "failed" and "no write permission" in outcome.error
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["manifest.json"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["outputs"] == [] and [d["file"] for d in manifest["discarded"]] == ["rows.csv"]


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


def _wait_for_rows(path: Path, size: int = 200, timeout: float = 30) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline and (not path.exists() or path.stat().st_size < size):
        time.sleep(0.05)
    assert path.exists(), f"{path} never appeared"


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
    rows = out / "rows.csv"
    _wait_for_rows(out / ".partial.rows.csv")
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


def _limited(limit_bytes: int):
    import resource

    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return apply


def test_a_file_size_limit_fails_the_run_and_lists_no_broken_file(write, tmp_path):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 400, size: 200}}
          one: {type: Counter, params: {count: 400}}
          csv: {type: CsvWriter, params: {path: big.csv}, inputs: {x: src.value}}
          npz: {type: NpzWriter, params: {path: small.npz}, inputs: {x: one.value}}
          sum: {type: JsonSummary, inputs: {x: src.value}}
    """)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "nodeflow.cli", "run", str(path), "-o", str(out),
                           "--no-progress"], capture_output=True, text=True, timeout=120,
                          preexec_fn=_limited(300 * 1024))
    assert proc.returncode == 1, proc.stderr
    assert "File too large" in proc.stderr and "not written: " in proc.stderr
    assert "big.csv" in proc.stderr and "wrote " + str(out / "big.csv") not in proc.stdout
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed"
    assert "big.csv" not in manifest["outputs"] and manifest["discarded"][0]["file"] == "big.csv"
    assert sorted(manifest["outputs"]) == ["small.npz", "summary.json"]
    failed_at = int(manifest["error"].split("at timestamp ")[1].split(":")[0])
    assert np.load(out / "small.npz")["x"].shape[0] in (failed_at, failed_at + 1)
    assert not (out / "big.csv").exists() and not list(out.glob(".partial.*"))


def test_a_video_cut_short_by_a_file_size_limit_is_an_error_naming_it(tmp_path):
    script = tmp_path / "video.py"
    script.write_text(f"""
import numpy as np
from pathlib import Path
from nodeflow.node import RunContext
from nodeflow_capture.io.video import FrameWriter
run = RunContext(Path({str(tmp_path / 'out')!r}))
writer = FrameWriter(run, "clip.mp4")
rng = np.random.default_rng(0)
try:
    for i in range(60):
        writer.write(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), i, 25.0)
    writer.close()
except OSError as exc:
    print("error:", exc)
""")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120,
                          preexec_fn=_limited(200 * 1024))
    assert "error: clip.mp4: writing frame" in proc.stdout and "File too large" in proc.stdout, \
        proc.stdout + proc.stderr


def test_a_writer_failing_at_frame_n_leaves_the_other_outputs_whole(load, write, tmp_path, registry):
    from nodeflow.stdlib import CsvWriter

    class FailingCsvWriter(CsvWriter):
        """CsvWriter that fails at timestamp 7."""

        def process(self, timestamp, x):
            if timestamp == 7:
                raise OSError("disk gone")
            return super().process(timestamp, x)

    registry.register(FailingCsvWriter)
    out = tmp_path / "out"
    graph = load(write("""
        nodes:
          src: {type: Counter, params: {count: 20}}
          bad: {type: FailingCsvWriter, params: {path: bad.csv}, inputs: {x: src.value}}
          good: {type: CsvWriter, params: {path: good.csv}, inputs: {x: src.value}}
          npz: {type: NpzWriter, params: {path: good.npz}, inputs: {x: src.value}}
    """), out_dir=out)
    outcome = run_graph(graph, out, progress=False)
    assert outcome.status == "failed" and "node 'bad'" in outcome.error and "disk gone" in outcome.error
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and sorted(manifest["outputs"]) == ["good.csv", "good.npz"]
    assert manifest["discarded"] == [{"file": "bad.csv", "reason": "node 'bad' failed: disk gone"}]
    assert not (out / "bad.csv").exists()
    rows = (out / "good.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(7))
    np.testing.assert_array_equal(np.load(out / "good.npz")["timestamps"], np.arange(7))
