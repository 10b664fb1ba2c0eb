"""The one-call entry point: read, check and compile a graph file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nodeflow.registry import REGISTRY, Registry
from nodeflow.spec import load_spec
from nodeflow.validate import CompiledGraph, compile_graph


def load_graph(
    path: str | Path,
    inputs: dict[str, Any] | None = None,
    overrides: list[str] | None = None,
    out_dir: str | Path | None = None,
    registry: Registry = REGISTRY,
    require_inputs: bool = True,
    allow_any_include: bool = False,
) -> CompiledGraph:
    """Load a graph file and compile it against the registry.

    Parameters
    ----------
    path : str or Path
        The YAML graph file.
    inputs : dict, optional
        Values of the graph's inputs (``-i name=value``).
    overrides : list of str, optional
        ``node.param=value`` / ``node.type=Type`` overrides (``-s``).
    out_dir : str or Path, optional
        The run's output folder, ``${out}`` in the graph.
    registry : Registry
        Where node types are looked up.
    require_inputs : bool
        False lets required inputs without a value be ``<name>`` placeholders.
    allow_any_include : bool
        Let ``include:`` name files outside the graph's folder and the shipped graphs.

    Raises
    ------
    nodeflow.errors.GraphInvalid
        Listing every problem found, each with file:line.
    """
    return compile_graph(load_spec(path, inputs, overrides, out_dir, require_inputs,
                                   allow_any_include), registry)
