"""Sweeps: variants (with grids) x clips, cached shared parts, the results table and plots."""

from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path

import pytest
from pydantic import Field

from nodeflow import REGISTRY, stdlib
from nodeflow.cli import main
from nodeflow.errors import NodeflowError
from nodeflow.sweep import load_sweep


class LoggedCounter(stdlib.Counter):
    """Counter that appends a line to ``log`` each time it is opened (one execution)."""

    class Params(stdlib.Counter.Params):
        log: str = Field(..., description="execution log")

    def open(self) -> None:
        with Path(self.params.log).open("a") as fh:
            fh.write("ran\n")


REGISTRY.register(LoggedCounter)

GRAPH = """
    name: tiny
    inputs:
      count: {default: 4}
      log: {required: true}
    nodes:
      src: {type: LoggedCounter, params: {count: "${count}", log: "${log}"}}
      a: {type: Affine, inputs: {x: src.value}}
      out: {type: JsonSummary, inputs: {x: a.y}}
"""

SWEEP = """
    sweep: tiny sweep
    graph: tiny.yaml
    mode: batch
    inputs: {log: "${sweep_dir}/executions.log"}
    clips:
      short: {count: 3}
      long: {count: 5}
      absent: {inputs: {count: 9}, needs: no/such/file}
    variants:
      plain: {}
      gain: {grid: {a.gain: [2, 10]}}
    report:
      file: summary.json
      columns: {mean: mean, peak: max}
      over_time: per_frame
      histogram: histogram
"""


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "tiny.yaml").write_text(textwrap.dedent(GRAPH))
    path = tmp_path / "sweep.yaml"
    path.write_text(textwrap.dedent(SWEEP))
    return path


def test_grids_expand_and_clips_whose_data_is_missing_are_skipped(sweep_file, tmp_path):
    sweep = load_sweep(sweep_file)
    assert list(sweep.variants()) == ["plain", "gain a.gain=2", "gain a.gain=10"]
    assert list(sweep.clips()) == ["short", "long"] and "absent" in sweep.skipped
    tasks = sweep.tasks(tmp_path / "out", None)
    assert len(tasks) == 6
    assert tasks[2].overrides == ("a.gain=2",) and tasks[2].inputs["count"] == 3
    assert tasks[0].inputs["log"] == str(tmp_path / "executions.log")


def test_ablate_writes_the_table_csv_and_plots_and_reuses_the_shared_source(sweep_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["ablate", str(sweep_file), "-o", str(out), "--cache-dir", str(tmp_path / "cache"),
                 "--no-progress"]) == 0
    table = (out / "results.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [r.split(" | ")[0][2:] for r in rows] == ["plain", "gain a.gain=2", "gain a.gain=10"]
    # medians over the clips (means 1.0 and 2.0 at gain 1): 1.5, x2, x10
    assert [r.split(" | ")[1] for r in rows] == ["1.5", "3", "15"]
    assert "clip absent: skipped" in table
    with (out / "results.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 6
    for png in ("error_curves.png", "error_over_time.png", "time_per_node.png"):
        assert (out / png).stat().st_size > 5000
    # the source ran once per clip; the other variants took it from the cache
    assert (tmp_path / "executions.log").read_text().count("ran") == 2
    runs = json.loads((out / "results.json").read_text())["runs"]
    assert all(r["status"] == "ok" for r in runs)
    assert "6 of 6 runs succeeded" in capsys.readouterr().out


def test_ablate_on_dask_gives_the_same_table(sweep_file, tmp_path):
    # Dask workers are other processes: they know the installed node types only.
    graph = tmp_path / "tiny.yaml"
    text = graph.read_text().replace("LoggedCounter", "Counter").replace(', log: "${log}"', "")
    graph.write_text(text.replace("  log: {required: true}\n", ""))
    sweep_file.write_text(sweep_file.read_text().replace("inputs: {log:", "# inputs: {log:"))
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert main(["ablate", str(sweep_file), "-o", str(local), "--no-cache", "--no-progress"]) == 0
    assert main(["ablate", str(sweep_file), "-o", str(dask), "--no-cache", "--no-progress",
                 "--executor", "dask", "--workers", "2"]) == 0

    def values(folder):
        return [r.split(" | ")[1:3] for r in (folder / "results.md").read_text().splitlines()
                if r.startswith("| ") and "---" not in r]

    assert values(local) == values(dask)


@pytest.mark.parametrize("text, message", [
    ("sweep: x\ngraph: none.yaml\nclips: {a: {}}\nvariants: {v: {}}\n", "does not exist"),
    ("sweep: x\ngraph: tiny.yaml\nclips: {a: {}}\nvariants: {v: {sett: []}}\n", "variants.v"),
    ("sweep: x\ngraph: tiny.yaml\nclips: {}\nvariants: {v: {}}\n", "at least one"),
    ("sweep: [unclosed\n", "not valid YAML"),
])
def test_bad_sweep_files_are_clear_errors(sweep_file, text, message):
    bad = sweep_file.parent / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(NodeflowError, match=message):
        load_sweep(bad)


OTHER_GRAPH = """
    name: other kind
    inputs:
      count: {default: 4}
    nodes:
      src: {type: Counter, params: {count: "${count}"}}
      a: {type: Affine, params: {gain: 3}, inputs: {x: src.value}}
      out: {type: JsonSummary, inputs: {x: a.y}}
"""


def test_a_clip_kind_with_its_own_graph_gets_its_own_table(sweep_file, tmp_path):
    graph = tmp_path / "tiny.yaml"
    graph.write_text(graph.read_text().replace("LoggedCounter", "Counter").replace(', log: "${log}"', "")
                     .replace("  log: {required: true}\n", "  extra: {default: 1}\n"))
    (tmp_path / "other.yaml").write_text(textwrap.dedent(OTHER_GRAPH))
    text = sweep_file.read_text().replace("inputs: {log:", "# inputs: {log:")
    text = text.replace("  absent: {inputs: {count: 9}, needs: no/such/file}",
                        "  elsewhere: {graph: other.yaml, kind: other, inputs: {count: 3}}")
    text = text.replace("  gain: {grid: {a.gain: [2, 10]}}", "  gain: {grid: {a.gain: [2, 10]}}\n"
                        "  extra input: {inputs: {extra: 5}}")
    sweep_file.write_text(text)
    sweep = load_sweep(sweep_file)
    assert sweep.clip_kind("short") == "tiny" and sweep.clip_kind("elsewhere") == "other"
    assert list(sweep.not_applicable()) == [("extra input", "elsewhere")]
    out = tmp_path / "out"
    assert main(["ablate", str(sweep_file), "-o", str(out), "--no-cache", "--no-progress"]) == 0
    table = (out / "results.md").read_text()
    assert "## tiny: short, long" in table and "## other: elsewhere" in table
    other = table.split("## other: elsewhere")[1]
    rows = [line for line in other.splitlines() if line.startswith("| ") and "---" not in line][1:]
    # the other graph's gain 3 unless the variant sets it: mean of 0, 1, 2 is 1 -> 3, then x2 / x10
    assert [r.split(" | ")[:2] for r in rows] == [["| plain", "3"], ["| gain a.gain=2", "2"],
                                                  ["| gain a.gain=10", "10"]]
    assert "extra input / elsewhere: not applicable — other.yaml has no input 'extra'" in table
