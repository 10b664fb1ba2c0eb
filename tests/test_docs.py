"""The documentation pages that are generated stay true: the node reference equals the registry."""

from __future__ import annotations

from pathlib import Path

from nodeflow import REGISTRY
from nodeflow.describe import describe_all, describe_markdown

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_node_reference_page_is_what_the_registry_declares():
    expected = describe_markdown(describe_all(REGISTRY))
    assert (DOCS / "nodes.md").read_text() == expected, (
        "docs/nodes.md is stale: run nodeflow nodes --format markdown -o docs/nodes.md")


def test_every_page_the_readme_links_exists():
    import re

    readme = (DOCS.parent / "README.md").read_text()
    for link in re.findall(r"\]\((docs/[^)#]+)", readme):
        assert (DOCS.parent / link).is_file(), link
