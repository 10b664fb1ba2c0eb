"""nodeflow validate: every shipped YAML file checks as what it is (graph, subgraph, sweep)."""

from __future__ import annotations

from pathlib import Path

import pytest

from nodeflow.checks import check_file
from nodeflow.cli import main
from nodeflow.errors import GraphInvalid
from nodeflow.spec import SHIPPED_GRAPHS

SHIPPED = sorted(SHIPPED_GRAPHS.rglob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(SHIPPED_GRAPHS)) for p in SHIPPED])
def test_every_shipped_yaml_file_validates(path):
    checked = check_file(path)
    assert checked.lines[0].startswith("ok")
    text = path.read_text()
    expected = "sweep" if "\nsweep:" in f"\n{text}" else "subgraph" if "stream_inputs:" in text else "graph"
    assert checked.kind == expected


def test_unset_required_inputs_are_reported_not_errors():
    checked = check_file(SHIPPED_GRAPHS / "ablations" / "real.yaml")
    assert checked.lines[1] == "inputs not set (required to run): reference, video"


def test_a_broken_subgraph_is_reported_in_its_own_file(tmp_path):
    core = (SHIPPED_GRAPHS / "capture_core.yaml").read_text().replace("type: LKTracker", "type: LKTrackr")
    broken = tmp_path / "core.yaml"
    broken.write_text(core)
    with pytest.raises(GraphInvalid, match=r"core\.yaml:\d+: .*unknown node type 'LKTrackr'"):
        check_file(broken)


def test_a_sweep_variant_with_a_bad_override_is_named(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"""
sweep: broken
graph: {SHIPPED_GRAPHS / 'ablations' / 'synthetic.yaml'}
clips:
  short: {{frames: 5}}
variants:
  fine: {{}}
  typo: {{set: ["capture/lm.iteratoins=3"]}}
""")
    with pytest.raises(GraphInvalid, match="variant 'typo' on clip 'short'") as info:
        check_file(sweep)
    assert "variant 'fine'" not in str(info.value)


def test_cache_info_and_clear(tmp_path, capsys):
    folder = tmp_path / "cache"
    (folder / "ab").mkdir(parents=True)
    (folder / "ab" / "abcd.pkl").write_bytes(b"x" * 2048)
    assert main(["cache", "info", "--cache-dir", str(folder)]) == 0
    assert "holds 1 entry" in capsys.readouterr().out
    assert main(["cache", "clear", "--cache-dir", str(folder)]) == 0
    assert "removed 1 entry" in capsys.readouterr().out
    assert not (folder / "ab").exists()


def test_quiet_and_verbose_anywhere(tmp_path, capsys):
    graph = tmp_path / "g.yaml"
    graph.write_text("nodes:\n  src: {type: Counter, params: {count: 3}}\n"
                     "  csv: {type: CsvWriter, inputs: {x: src.value}}\n")
    assert main(["run", str(graph), "-o", str(tmp_path / "a"), "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert main(["-v", "run", str(graph), "-o", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "stream mode, into" in out and "mean ms" in out and "wrote" in out
    assert Path(tmp_path / "a" / "values.csv").is_file()
