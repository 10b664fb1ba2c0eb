"""Many-clip runs: local and Dask executors agree, failures are reported, finished clips are skipped."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from nodeflow.cli import main
from nodeflow.executors import LocalExecutor, Task, exit_code, run_task, run_tasks

GRAPH = """
    name: tiny
    inputs:
      count: {required: true}
      gain: {default: 2.0}
    nodes:
      src: {type: Counter, params: {count: "${count}"}}
      a: {type: Affine, params: {gain: "${gain}"}, inputs: {x: src.value}}
      out: {type: JsonSummary, inputs: {x: a.y}}
"""


@pytest.fixture
def graph(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(textwrap.dedent(GRAPH))
    return path


def _tasks(graph, root, counts):
    return [Task(str(graph), {"count": c}, (), str(root / f"clip{c}"), labels={"clip": str(c)})
            for c in counts]


def _summaries(root, counts):
    return [json.loads((root / f"clip{c}" / "summary.json").read_text()) for c in counts]


def test_local_executor_runs_each_clip_into_its_folder(graph, tmp_path):
    results = run_tasks(_tasks(graph, tmp_path, [3, 5]), LocalExecutor(), progress=False)
    assert [r["status"] for r in results] == ["ok", "ok"]
    assert [s["mean"] for s in _summaries(tmp_path, [3, 5])] == [2.0, 4.0]
    assert json.loads((tmp_path / "clip3" / "manifest.json").read_text())["status"] == "ok"
    assert exit_code(results) == 0


def test_a_failing_clip_is_reported_and_the_others_finish(graph, tmp_path):
    results = run_tasks(_tasks(graph, tmp_path, [3, -1, 4]), LocalExecutor(), progress=False)
    assert [r["status"] for r in results] == ["ok", "invalid", "ok"]
    assert "greater than or equal to 0" in results[1]["error"]
    assert exit_code(results) == 3
    assert (tmp_path / "clip4" / "summary.json").is_file()


def test_a_finished_clip_is_skipped_unless_forced(graph, tmp_path):
    task = _tasks(graph, tmp_path, [3])[0]
    assert run_task(task)["status"] == "ok"
    assert run_task(task)["status"] == "done"
    assert run_task(task, force=True)["status"] == "ok"
    changed = Task(task.graph, {"count": 4}, (), task.out_dir, labels=task.labels)
    assert run_task(changed)["status"] == "ok", "other inputs into the same folder are not 'done'"


def test_a_finished_clip_runs_again_when_what_the_graph_runs_changed(graph, tmp_path, monkeypatch):
    """Same graph file, inputs and overrides — but another default parameter, or edited node code."""
    task = _tasks(graph, tmp_path, [3])[0]
    assert run_task(task)["status"] == "ok"
    graph.write_text(textwrap.dedent(GRAPH).replace("gain: {default: 2.0}", "gain: {default: 3.0}"))
    assert run_task(task)["status"] == "ok"
    assert _summaries(tmp_path, [3])[0]["mean"] == 3.0
    assert run_task(task)["status"] == "done"
    import nodeflow.executors as executors

    monkeypatch.setattr(executors, "code_hash", lambda cls: "edited")
    assert run_task(task)["status"] == "ok", "a node module edited since is not 'done'"


def test_dask_local_cluster_gives_the_same_results_as_the_local_executor(graph, tmp_path):
    from nodeflow.executors import DaskExecutor

    counts = [2, 3, 4, 5]
    local = run_tasks(_tasks(graph, tmp_path / "local", counts), LocalExecutor(), progress=False)
    executor = DaskExecutor(workers=2)
    try:
        dask = run_tasks(_tasks(graph, tmp_path / "dask", counts), executor, progress=False)
    finally:
        executor.close()
    assert [r["status"] for r in dask] == [r["status"] for r in local] == ["ok"] * 4
    assert _summaries(tmp_path / "dask", counts) == _summaries(tmp_path / "local", counts)


def test_batch_command_local_and_dask_with_a_failing_clip(graph, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", str(graph), "3", "-1", "4", "-o", str(out), "--no-progress"]) == 3
    text = capsys.readouterr().out
    assert "invalid" in text and "2 of 3 clips succeeded" in text
    summary = json.loads((out / "batch.json").read_text())
    assert [r["status"] for r in summary["runs"]] == ["ok", "invalid", "ok"]
    assert main(["batch", str(graph), "3", "4", "6", "-o", str(out), "--executor", "dask", "--workers", "2",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "3 of 3 clips succeeded (2 already done)" in text
    assert json.loads((out / "6" / "summary.json").read_text())["frames"] == 6


def test_batch_command_needs_to_know_the_clip_input(tmp_path, capsys):
    path = tmp_path / "two.yaml"
    path.write_text(textwrap.dedent(GRAPH).replace("gain: {default: 2.0}", "gain: {required: true}"))
    assert main(["batch", str(path), "3", "-o", str(tmp_path / "o")]) == 2
    assert "--clip-input" in capsys.readouterr().err
    assert main(["batch", str(path), "3", "--clip-input", "cuont", "-o", str(tmp_path / "o")]) == 2
    assert "did you mean 'count'" in capsys.readouterr().err


SLOW = """
    name: slow
    inputs:
      count: {required: true}
    nodes:
      src: {type: Counter, params: {count: "${count}"}}
      slow: {type: Sleep, params: {ms: 4}, inputs: {x: src.value}}
      csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: slow.y}}
"""


def _interrupt_batch(tmp_path, executor: list[str], clips: list[str]):
    import os
    import signal
    import subprocess
    import sys
    import time

    graph = tmp_path / "slow.yaml"
    graph.write_text(textwrap.dedent(SLOW))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "nodeflow.cli", "batch", str(graph), *clips, "-o", str(out),
               "--no-progress", *executor]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ | {"PYTHONUNBUFFERED": "1"})
    deadline = time.time() + 90
    first = out / clips[0] / ".partial.rows.csv"
    while time.time() < deadline and (not first.exists() or first.stat().st_size < 100):
        time.sleep(0.05)
    assert first.exists(), proc.stderr.read() if proc.poll() is not None else "no rows yet"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr
    runs = {Path(r["out_dir"]).name: r for r in json.loads((out / "batch.json").read_text())["runs"]}
    return out, runs


def _assert_interrupted_clip(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    rows = (folder / "rows.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(len(rows) - 1))


def test_ctrl_c_stops_a_local_batch_and_records_every_clip(tmp_path):
    out, runs = _interrupt_batch(tmp_path, [], ["5000", "7", "8"])
    assert runs["5000"]["status"] == "interrupted"
    assert runs["7"]["status"] == runs["8"]["status"] == "pending"
    _assert_interrupted_clip(out / "5000")
    assert not (out / "7").exists()


def test_ctrl_c_stops_a_dask_batch_and_records_every_clip(tmp_path):
    out, runs = _interrupt_batch(tmp_path, ["--executor", "dask", "--workers", "1"], ["5000", "6000", "9"])
    assert runs["5000"]["status"] == "interrupted"
    assert runs["6000"]["status"] == runs["9"]["status"] == "pending"
    _assert_interrupted_clip(out / "5000")
    assert not (out / "6000" / "manifest.json").exists()
    assert not (out / ".stop").exists()


def test_a_clip_replaced_by_other_content_runs_again(tmp_path):
    import os

    graph = tmp_path / "file.yaml"
    graph.write_text(textwrap.dedent("""
        inputs:
          clip: {required: true}
        nodes:
          src: {type: Counter, params: {count: 3}}
          out: {type: JsonSummary, params: {path: "summary.json"}, inputs: {x: src.value}}
    """))
    clip = tmp_path / "clip.txt"
    clip.write_text("first take")
    task = Task(str(graph), {"clip": str(clip)}, (), str(tmp_path / "out" / "clip"))
    assert run_task(task)["status"] == "ok"
    assert run_task(task)["status"] == "done"
    clip.write_text("another take, longer")
    os.utime(clip, ns=(clip.stat().st_atime_ns, clip.stat().st_mtime_ns + 10**9))
    assert run_task(task)["status"] == "ok"


KILLER = '''
import os
from pathlib import Path

from nodeflow.node import Node
from nodeflow.ports import Array, Input, Output


class DieOnce(Node):
    """Kills its worker process the first time it runs (a marker file remembers)."""

    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def process(self, timestamp, x):
        marker = Path(os.environ["DIE_ONCE_MARKER"])
        if timestamp == 2 and not marker.exists():
            marker.write_text("died")
            os._exit(1)
        return {"y": x}
'''


def test_a_worker_death_is_retried_and_recorded(tmp_path):
    import os
    import subprocess
    import sys

    site = tmp_path / "site"
    info = site / "dieonce-0.dist-info"
    info.mkdir(parents=True)
    (site / "dieonce.py").write_text(KILLER)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: dieonce\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[nodeflow.nodes]\ndieonce = dieonce\n")
    graph = tmp_path / "g.yaml"
    graph.write_text(textwrap.dedent("""
        inputs:
          count: {required: true}
        nodes:
          src: {type: Counter, params: {count: "${count}"}}
          die: {type: DieOnce, inputs: {x: src.value}}
          out: {type: JsonSummary, inputs: {x: die.y}}
    """))
    out = tmp_path / "out"
    env = os.environ | {"PYTHONPATH": f"{site}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
                        "DIE_ONCE_MARKER": str(tmp_path / "died")}
    proc = subprocess.run([sys.executable, "-m", "nodeflow.cli", "batch", str(graph), "5", "-o", str(out),
                           "--executor", "dask", "--workers", "1", "--no-progress"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (tmp_path / "died").exists()
    run = json.loads((out / "batch.json").read_text())["runs"][0]
    assert run["status"] == "ok" and run["retries"] == 1
    assert "after 1 worker deaths" in proc.stdout
    assert json.loads((out / "5" / "summary.json").read_text())["frames"] == 5
    assert not (out / "5" / ".attempts").exists()
