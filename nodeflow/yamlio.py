"""YAML loading that remembers line numbers and refuses duplicate keys.

PyYAML's SafeLoader forgets where a value came from and silently keeps the last
of two equal keys; graph validation needs both, so mappings load as
:class:`LineDict`, which records the line of each key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from nodeflow.errors import Location, Problem


class LineDict(dict):
    """A dict that knows the 1-based line of itself and of each of its keys."""

    line: int | None = None
    key_lines: dict

    def line_of(self, key: str) -> int | None:
        """Line where ``key`` was written, falling back to the mapping's own line."""
        return getattr(self, "key_lines", {}).get(key, self.line)


class _LineLoader(yaml.SafeLoader):
    problems: list[Problem]
    filename: str


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> LineDict:
    loader.flatten_mapping(node)
    result = LineDict()
    result.line = node.start_mark.line + 1
    result.key_lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        line = key_node.start_mark.line + 1
        if key in result:
            first = result.key_lines[key]
            loader.problems.append(
                Problem(
                    Location(loader.filename, line),
                    f"duplicate key '{key}' (first written at line {first}); ids must be unique",
                )
            )
            continue
        result[key] = loader.construct_object(value_node, deep=True)
        result.key_lines[key] = line
    return result


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml_text(text: str, filename: str) -> tuple[Any, list[Problem]]:
    """Parse YAML text; return the document and the problems found (never raises).

    Parameters
    ----------
    text : str
        The YAML source.
    filename : str
        Name used in problem locations.

    Returns
    -------
    tuple
        ``(document or None, problems)``; a syntax error gives ``None`` and one
        problem at the line where the parser stopped.
    """
    try:
        loader = _LineLoader(text)
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        return None, [Problem(Location(filename, line),
                              f"not a text file: character #x{exc.character:04x} is not allowed in YAML")]
    loader.problems = []
    loader.filename = filename
    try:
        doc = loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        what = exc.problem or str(exc)
        if exc.context:
            what = f"{exc.context}, {what}"
        return None, [Problem(Location(filename, line), f"malformed YAML: {what}")]
    except yaml.YAMLError as exc:
        return None, [Problem(Location(filename), f"malformed YAML: {exc}")]
    finally:
        loader.dispose()
    return doc, loader.problems


def load_yaml_file(path: Path) -> tuple[Any, list[Problem]]:
    """Read and parse a YAML file; an unreadable file is a problem, not an exception."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        return None, [Problem(Location(str(path)), f"cannot read graph file: {exc.strerror}")]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        return None, [Problem(Location(str(path), line),
                              f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                              "graph files are UTF-8 YAML")]
    return load_yaml_text(text, str(path))


def parse_scalar(text: str) -> Any:
    """Parse a command-line value the way YAML would (``3`` → int, ``[1,2]`` → list)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text
