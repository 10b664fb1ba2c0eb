"""The documentation pages that are generated stay true: the node reference equals the registry."""

from __future__ import annotations

from pathlib import Path

from nodeflow.describe import describe_all, describe_markdown
from nodeflow.registry import Registry

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_node_reference_page_is_what_the_registry_declares():
    expected = describe_markdown(describe_all(Registry()))  # the installed types, not the tests' own
    assert (DOCS / "nodes.md").read_text() == expected, (
        "docs/nodes.md is stale: run nodeflow nodes --format markdown -o docs/nodes.md")


def test_every_page_the_readme_links_exists():
    import re

    readme = (DOCS.parent / "README.md").read_text()
    for link in re.findall(r"\]\((docs/[^)#]+)", readme):
        assert (DOCS.parent / link).is_file(), link


def test_a_benchmark_rewrites_only_its_own_table(tmp_path, monkeypatch):
    import sys

    sys.path.insert(0, str(DOCS.parent / "benchmarks"))
    import results_io

    page = tmp_path / "page.md"
    page.write_text("intro\n<!-- bench:speed -->\nold\n<!-- /bench:speed -->\nafter\n")
    monkeypatch.setattr(results_io, "DOCS", tmp_path)
    results_io.write_doc_table("page.md", "speed", results_io.markdown_table(["a", "b"], [[1, 2]]))
    assert page.read_text() == ("intro\n<!-- bench:speed -->\n| a | b |\n|---|---|\n| 1 | 2 |\n"
                                "<!-- /bench:speed -->\nafter\n")


def _benchmark_tables() -> dict[str, tuple[str, str, str]]:
    """marker -> (page, table, benchmark script): every table the benchmarks build from their kept JSON."""
    import importlib
    import json
    import sys

    sys.path.insert(0, str(DOCS.parent / "benchmarks"))
    out = {}
    for script in sorted((DOCS.parent / "benchmarks").glob("*.py")):
        module = importlib.import_module(script.stem)
        if not hasattr(module, "doc_tables"):
            continue
        results = (module.load_results() if hasattr(module, "load_results")
                   else json.loads(module.RESULTS_JSON.read_text()))
        for name, (page, table) in module.doc_tables(results).items():
            assert name not in out, f"two benchmarks write the {name} table"
            out[name] = (page, table, script.name)
    return out


def test_every_benchmark_table_says_what_the_kept_results_say():
    import re

    import results_io

    tables = _benchmark_tables()
    for name, (page, table, script) in tables.items():
        assert results_io.doc_table(page, name) == table, (
            f"{page}: the {name} table is not what benchmarks/results holds; run {script} --docs")
    marker = re.compile(r"<!-- bench:(\w+) -->")
    pages = [*DOCS.glob("*.md"), DOCS.parent / "README.md"]
    written = {name for page in pages for name in marker.findall(page.read_text())}
    assert written == set(tables), f"markers no benchmark writes: {sorted(written - set(tables))}"


def test_the_benchmark_tables_of_the_docs_are_filled():
    import re

    table = re.compile(r"<!-- bench:(\w+) -->\n(.*?)<!-- /bench:\1 -->", re.S)
    for page in [*DOCS.glob("*.md"), DOCS.parent / "README.md"]:
        for name, body in table.findall(page.read_text()):
            assert body.count("\n") >= 3, f"{page.name}: the {name} table is empty (run with --docs)"
