"""Output folders: refused when they hold a run, replaced with --force, locked, checked."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nodeflow.cli import main
from nodeflow.outdir import OutputFolderError, claim, remove_leftovers

GRAPH = """
nodes:
  src: {type: Counter, params: {count: COUNT}}
  csv: {type: CsvWriter, params: {path: PATH}, inputs: {x: src.value}}
"""


def _graph(tmp_path: Path, count: int = 5, path: str = "rows.csv", name: str = "g.yaml") -> Path:
    graph = tmp_path / name
    graph.write_text(GRAPH.replace("COUNT", str(count)).replace("PATH", path))
    return graph


def _run(*args: str) -> int:
    return main(["run", *args, "--no-progress"])


def test_a_folder_holding_an_earlier_run_is_refused_and_left_as_it_was(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(str(_graph(tmp_path, 5)), "-o", str(out)) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert _run(str(_graph(tmp_path, 3, name="other.yaml")), "-o", str(out)) == 2
    err = capsys.readouterr().err
    assert "holds an earlier run" in err and "--force" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_force_removes_the_earlier_runs_files_first(tmp_path):
    out = tmp_path / "out"
    assert _run(str(_graph(tmp_path, 5, path="old/deep/rows.csv")), "-o", str(out)) == 0
    (out / "notes.txt").write_text("the user's own file")
    assert _run(str(_graph(tmp_path, 3, name="new.yaml")), "-o", str(out), "--force") == 0
    assert not (out / "old").exists()
    assert (out / "notes.txt").read_text() == "the user's own file"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["outputs"] == ["rows.csv"]
    assert len((out / "rows.csv").read_text().splitlines()) == 4


def test_a_second_concurrent_run_into_the_same_folder_refuses_at_once(tmp_path):
    slow = tmp_path / "slow.yaml"
    slow.write_text("""
nodes:
  src: {type: Counter, params: {count: 400}}
  slow: {type: Sleep, params: {ms: 20}, inputs: {x: src.value}}
  csv: {type: CsvWriter, params: {path: rows.csv}, inputs: {x: slow.y}}
""")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "nodeflow.cli", "run", str(slow), "-o", str(out), "--no-progress"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 30
    while time.time() < deadline and not (out / ".partial.rows.csv").exists():
        time.sleep(0.05)
    t0 = time.time()
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert second.returncode == 2 and "in use by another run" in second.stderr
    assert time.time() - t0 < 10
    _, err = first.communicate(timeout=60)
    assert first.returncode == 0, err
    rows = (out / "rows.csv").read_text().splitlines()
    assert len(rows) == 401 and [int(r.split(",")[0]) for r in rows[1:]] == list(range(400))
    assert json.loads((out / "manifest.json").read_text())["status"] == "ok"


def test_a_lock_left_by_a_killed_run_does_not_block(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".nodeflow.lock").write_text("12345")
    with claim(out) as held:
        assert held.folder == out


@pytest.mark.parametrize("case", ["file", "below_file"])
def test_an_output_path_that_is_not_a_folder_is_a_usage_error(tmp_path, capsys, case):
    target = tmp_path / "taken"
    target.write_text("a file")
    out = target if case == "file" else target / "sub"
    assert _run(str(_graph(tmp_path)), "-o", str(out)) == 2
    err = capsys.readouterr().err
    assert ("is a file" if case == "file" else "is below the file") in err
    assert "internal error" not in err and target.read_text() == "a file"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_output_folder_that_is_not_writable_is_a_usage_error(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert _run(str(_graph(tmp_path)), "-o", str(locked / "out")) == 2
    assert "not writable" in capsys.readouterr().err


def test_claim_refuses_and_replaces(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"outputs": ["a.csv", "../escape.txt"]}))
    (tmp_path / "a.csv").write_text("old")
    (tmp_path.parent / "escape.txt").write_text("outside")
    with pytest.raises(OutputFolderError, match="earlier run"):
        claim(tmp_path)
    with claim(tmp_path, replace=True):
        assert not (tmp_path / "a.csv").exists() and not (tmp_path / "manifest.json").exists()
    assert (tmp_path.parent / "escape.txt").read_text() == "outside"


def test_leftovers_of_a_killed_run_are_removed_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    for name in (".partial.rows.csv", "sub/.partial.frame_00001.ply", ".spill-abc.bin"):
        (out / name).write_text("half")
    assert _run(str(_graph(tmp_path)), "-o", str(out)) == 0
    assert not list(out.rglob(".partial.*")) and not list(out.glob(".spill-*"))
    assert remove_leftovers(out) == []


def test_writers_write_inside_the_output_folder_only(tmp_path, capsys):
    out = tmp_path / "out"
    outside = tmp_path / "outside.csv"
    graph = _graph(tmp_path, path="../outside.csv")
    assert _run(str(graph), "-o", str(out)) == 1
    err = capsys.readouterr().err
    assert "leads outside the output folder" in err and not outside.exists()
    absolute = _graph(tmp_path, path=str(tmp_path / "abs.csv"), name="abs.yaml")
    assert _run(str(absolute), "-o", str(tmp_path / "out2")) == 1
    assert not (tmp_path / "abs.csv").exists()
    assert _run(str(graph), "-o", str(tmp_path / "out3"), "--allow-outside") == 0
    assert len(outside.read_text().splitlines()) == 6
