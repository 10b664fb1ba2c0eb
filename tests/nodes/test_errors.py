"""Library errors: plain ValueErrors that the node and CLI boundary report as messages."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from nodeflow_capture.capture.meshing import MeshingError
from nodeflow_capture.errors import InputError
from nodeflow_capture.evaluation.reference import ReferenceFileError

from nodeflow.errors import NodeFailed, is_message

ROOT = Path(__file__).resolve().parents[2]
LIBRARIES = ["nodes/asm", "nodes/capture", "nodes/evaluation", "nodes/io", "nodes/retarget",
             "nodes/stereo", "nodes/face_images.py", "nodes/markup.py", "nodes/geometry.py",
             "viewer/run_data.py", "viewer/scene.py"]


def _library_files():
    for entry in LIBRARIES:
        path = ROOT / entry
        yield from sorted(path.glob("*.py")) if path.is_dir() else [path]


@pytest.mark.parametrize("error", [InputError, MeshingError, ReferenceFileError])
def test_library_errors_are_value_errors_reported_as_messages(error):
    exc = error("the feature points enclose no area")
    assert isinstance(exc, ValueError) and is_message(exc)
    failed = NodeFailed("mesh", "Delaunay", 3, exc)
    assert str(failed) == "the feature points enclose no area (node 'mesh', Delaunay, at timestamp 3)"


def test_an_ordinary_bug_is_not_reported_as_a_message():
    assert not is_message(ValueError("negative dimensions are not allowed"))
    assert "failed at timestamp 3: ValueError" in str(NodeFailed("m", "T", 3, ValueError("x")))


@pytest.mark.parametrize("path", list(_library_files()), ids=lambda p: str(p.relative_to(ROOT)))
def test_library_modules_do_not_use_the_cli_error(path):
    tree = ast.parse(path.read_text())
    names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
             and node.module == "nodeflow.errors" for alias in node.names}
    assert not names, f"{path.name} imports {names} from nodeflow.errors"
