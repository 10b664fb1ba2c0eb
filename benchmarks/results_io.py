"""Writing a benchmark's figures: the JSON file its ``--json`` option names, and its table in docs/.

A docs page holds a benchmark's table between ``<!-- bench:NAME -->`` and
``<!-- /bench:NAME -->``; :func:`write_doc_table` replaces what is between, so
the page says what the last run measured. A benchmark with tables has
``RESULTS_JSON`` (where ``--docs`` keeps its figures) and ``doc_tables(results)``
(marker name -> (page, table)); ``tests/test_docs.py`` rebuilds every table
from the committed JSON and compares it with the page.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_results(path: Path | None, results: Any) -> None:
    """Write ``results`` as JSON to ``path`` (folders created) and say so; nothing when ``path`` is None."""
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=1))
    print(f"wrote {path}")


ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RESULTS = ROOT / "benchmarks" / "results"


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown table of ``rows`` under ``header``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"


def doc_table(page: str, name: str) -> str:
    """The table now between the ``bench:name`` markers of ``docs/page`` (``../README.md`` for the README)."""
    path = DOCS / page
    text = path.read_text()
    start, end = _markers(name)
    if start not in text or end not in text:
        raise SystemExit(f"{path} has no {start} ... {end} markers for this table")
    return text.split(start, 1)[1].split(end, 1)[0].strip("\n")


def write_doc_table(page: str, name: str, table: str) -> None:
    """Put ``table`` between the ``bench:name`` markers of ``docs/page`` and say so."""
    doc_table(page, name)
    path = DOCS / page
    text = path.read_text()
    start, end = _markers(name)
    before, rest = text.split(start, 1)
    after = rest.split(end, 1)[1]
    path.write_text(f"{before}{start}\n{table}\n{end}{after}")
    print(f"wrote the {name} table in {path}")


def write_doc_tables(tables: dict[str, tuple[str, str]]) -> None:
    """:func:`write_doc_table` for every ``name -> (page, table)``."""
    for name, (page, table) in tables.items():
        write_doc_table(page, name, table)


def save_figure(fig: Any, path: Path) -> None:
    """Lay out a matplotlib figure, write it to ``path``, close it and say so."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    print(f"wrote {path}")
