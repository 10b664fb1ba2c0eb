"""The nodeflow command: exit codes and messages, never tracebacks."""

from __future__ import annotations

import json
import textwrap

import pytest

from nodeflow import REGISTRY
from nodeflow.cli import main

from .conftest import Counted, FailAt

GOOD = """
    name: tiny
    nodes:
      src: {type: Counter, params: {count: 5}}
      a: {type: Affine, inputs: {x: src.value}}
      csv: {type: CsvWriter, inputs: {x: a.y}}
"""


@pytest.fixture
def graph_file(tmp_path):
    def make(text: str = GOOD):
        path = tmp_path / "g.yaml"
        path.write_text(textwrap.dedent(text))
        return path

    return make


def test_validate_ok_and_invalid(graph_file, capsys):
    assert main(["validate", str(graph_file())]) == 0
    assert "ok (3 nodes, 2 edges, 1 source)" in capsys.readouterr().out
    bad = graph_file(GOOD.replace("Affine", "Afine"))
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "unknown node type 'Afine'" in err and "did you mean 'Affine'" in err
    assert "Traceback" not in err


def test_validate_missing_file(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read graph file" in capsys.readouterr().err


def test_run_stream_and_batch_with_cache(graph_file, tmp_path, capsys):
    path = graph_file()
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--profile", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "mean ms" in text and "manifest:" in text
    assert (out / "profile.json").is_file() and (out / "values.csv").is_file()
    cache = tmp_path / "cache"
    args = ["run", str(path), "-o", str(out), "--mode", "batch", "--cache-dir", str(cache), "--force"]
    assert main(args) == 0
    assert "3 nodes ran, 0 from cache" in capsys.readouterr().out
    assert main([*args, "-s", "a.gain=3"]) == 0
    assert "2 nodes ran, 1 from cache (src)" in capsys.readouterr().out


def test_run_failing_node_message_and_exit_code(graph_file, tmp_path, capsys):
    REGISTRY.register(FailAt)
    path = graph_file(GOOD.replace("type: Affine", "type: FailAt, params: {at: 2}"))
    assert main(["run", str(path), "-o", str(tmp_path / "o"), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "node 'a' (FailAt) failed at timestamp 2: ValueError: bad packet at 2" in err
    assert "Traceback" not in err


def test_run_over_many_values(graph_file, tmp_path, capsys):
    REGISTRY.register(FailAt)
    path = graph_file("""
        inputs: {at: 100}
        nodes:
          src: {type: Counter, params: {count: 5}}
          a: {type: FailAt, params: {at: "${at}"}, inputs: {x: src.value}}
    """)
    code = main(["run", str(path), "-o", str(tmp_path / "many"), "--over", "at=100,2", "--no-progress"])
    assert code == 3
    out = capsys.readouterr().out
    assert "1 of 2 clips succeeded" in out and "timestamp 2" in out


def test_type_swap_from_the_command_line(graph_file, tmp_path):
    REGISTRY.register(Counted)
    path = graph_file()
    assert main(["run", str(path), "-o", str(tmp_path / "o"), "-s", "a.type=Counted",
                 "--no-progress"]) == 0
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert manifest["graph"]["nodes"]["a"]["type"] == "Counted"
    assert manifest["overrides"] == ["a.type=Counted"]


def test_bad_input_flag(graph_file, capsys):
    assert main(["run", str(graph_file()), "-i", "novalue"]) == 2
    assert "-i wants NAME=VALUE" in capsys.readouterr().err


def test_nodes_lists_types_ports_and_params(capsys):
    assert main(["nodes", "Counter", "Affine"]) == 0
    text = capsys.readouterr().out
    assert "Counter  (source" in text and "value: (N) float64" in text
    assert "count: integer = 100 [>= 0] — number of packets" in text
    assert main(["nodes", "--format", "json"]) == 0
    names = {n["type"] for n in json.loads(capsys.readouterr().out)}
    assert {"Counter", "Affine", "Add", "CsvWriter"} <= names
    assert main(["nodes", "Countr"]) == 2
    assert "did you mean 'Counter'" in capsys.readouterr().err


def test_graph_drawing(graph_file, capsys):
    assert main(["graph", str(graph_file()), "--format", "dot"]) == 0
    dot = capsys.readouterr().out
    assert dot.startswith('digraph "tiny"') and '"src" -> "a"' in dot
    assert main(["graph", str(graph_file()), "--format", "mermaid"]) == 0
    assert "src -- \"value → x\" --> a" in capsys.readouterr().out


def test_graph_drawing_needs_no_values_for_required_inputs(graph_file, capsys):
    path = graph_file("""
        inputs: {n: {required: true}}
        nodes:
          src: {type: Counter, params: {count: 3}}
          w: {type: CsvWriter, params: {path: "${n}.csv"}, inputs: {x: src.value}}
    """)
    assert main(["graph", str(path), "--format", "mermaid"]) == 0
    capsys.readouterr()
    assert main(["validate", str(path)]) == 0
    assert "inputs not set (required to run): n" in capsys.readouterr().out
    assert main(["run", str(path), "-o", str(path.parent / "out"), "--no-progress"]) == 2
    assert "required input 'n' has no value" in capsys.readouterr().err


class _FakeEntryPoint:
    name, value = "hello", "tests.nodeflow.test_cli:register_hello"

    @staticmethod
    def load():
        return register_hello


class _BrokenEntryPoint:
    name, value = "broken", "nowhere:register"

    @staticmethod
    def load():
        raise ImportError("no module named nowhere")


def register_hello(sub):
    hello = sub.add_parser("hello", help="say hello")
    hello.add_argument("--who", default="world")
    hello.set_defaults(handler=lambda args: print(f"hello {args.who}") or 0)


def test_plugin_commands_come_from_entry_points_and_a_broken_one_only_warns(monkeypatch, capsys):
    import importlib.metadata

    from nodeflow import cli

    real = importlib.metadata.entry_points

    def fake(group=None, **kw):
        if group == cli.COMMAND_ENTRY_POINTS:
            return [_FakeEntryPoint, _BrokenEntryPoint]
        return real(group=group, **kw)

    monkeypatch.setattr(cli.importlib.metadata, "entry_points", fake)
    with pytest.warns(UserWarning, match="'broken'.*failed to load"):
        assert main(["hello", "--who", "nodeflow"]) == 0
    assert "hello nodeflow" in capsys.readouterr().out


@pytest.mark.parametrize(("content", "message"), [
    (b"nodes:\n  a: {type: Counter}\x00\n", "graph.yaml:2: not a text file: character #x0000"),
    (b"nodes:\n  a: {type: Coun\xff\xfeter}\n", "graph.yaml:2: not UTF-8 text (byte 0xff at offset 23)"),
])
def test_a_graph_that_is_not_utf8_text_is_a_usage_error(tmp_path, capsys, content, message):
    path = tmp_path / "graph.yaml"
    path.write_bytes(content)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "internal error" not in err


def test_an_include_outside_the_graphs_folder_is_refused_and_never_quoted(tmp_path, capsys):
    secret = tmp_path / "secret.txt"
    secret.write_text("root:$6$hash:19000:0:99999:7:::\nsecond: line\n")
    folder = tmp_path / "graphs"
    folder.mkdir()
    graph = folder / "g.yaml"
    graph.write_text("inputs:\n  core: {default: none.yaml}\nnodes:\n  src: {type: Counter}\n"
                     "  c: {include: '${core}', inputs: {x: src.value}}\n")
    assert main(["validate", str(graph), "-i", f"core={secret}"]) == 2
    err = capsys.readouterr().err
    assert "is outside the graph's folder and the shipped graphs" in err and "--allow-any-include" in err
    assert main(["validate", str(graph), "-i", f"core={secret}", "--allow-any-include"]) == 2
    err = capsys.readouterr().err
    assert "not a graph file" in err and "its content is not shown" in err
    assert "root" not in err.replace(str(tmp_path), "") and "second" not in err


def test_debug_is_accepted_after_the_subcommand(tmp_path, capsys):
    path = tmp_path / "graph.yaml"
    path.write_text("nodes:\n  a: {type: Counter}\n")
    assert main(["validate", str(path), "--debug"]) == 0
    assert main(["--debug", "validate", str(path)]) == 0


def test_a_shipped_graph_is_found_by_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "demo"]) == 0
    assert "demo.yaml: ok" in capsys.readouterr().out
    assert main(["validate", "ablations/real", "-i", "video=x.mp4", "-i", "reference=r.npz"]) == 0
    capsys.readouterr()
    assert main(["validate", "no_such_graph"]) == 2
    assert "shipped graphs: " in capsys.readouterr().err
