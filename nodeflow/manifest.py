"""The run manifest: what ran, with what, how long, and what it wrote (``manifest.json``)."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import re
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from nodeflow import __version__
from nodeflow.jsonfile import dumps
from nodeflow.outdir import PARTIAL_PREFIX
from nodeflow.validate import CompiledGraph

DISTRIBUTION = "nodeflow-capture"
"""The distribution's name on PyPI (``nodeflow`` there is another project); it installs ``nodeflow``."""


def package_versions() -> dict[str, str]:
    """Versions of Python, nodeflow and every installed dependency of nodeflow."""
    versions = {"python": platform.python_version(), "nodeflow": __version__}
    try:
        requirements = importlib.metadata.requires(DISTRIBUTION) or []
    except importlib.metadata.PackageNotFoundError:
        requirements = []
    for req in requirements:
        if "extra ==" in req:
            continue
        name = re.split(r"[<>=!~;\[ ]", req, maxsplit=1)[0]
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def build_manifest(graph: CompiledGraph, mode: str, started: str, status: str,
                   error: str | None, profile: dict[str, Any], written: list[Path],
                   cache_status: dict[str, str] | None, out_dir: Path,
                   report: list[str] | None = None,
                   discarded: list[tuple[Path, str]] | None = None) -> dict[str, Any]:
    """Assemble the manifest of one run."""
    return {
        "nodeflow_manifest": 1,
        "graph_file": str(Path(graph.spec.file).resolve()),
        "graph": graph.spec.as_dict(),
        "overrides": graph.spec.overrides,
        "params": {nid: cn.params.model_dump(mode="json") for nid, cn in graph.nodes.items()},
        "mode": mode,
        "status": status,
        "error": error,
        "started": started,
        "ended": now(),
        "command": sys.argv,
        "versions": package_versions(),
        "platform": platform.platform(),
        "timings": profile,
        "cache": cache_status,
        "report": list(report or []),
        "outputs": [_relative(p, out_dir) for p in written],
        "discarded": [{"file": _relative(p, out_dir), "reason": why} for p, why in discarded or []],
    }


def _relative(path: Path, out_dir: Path) -> str:
    return str(path.relative_to(out_dir)) if path.is_relative_to(out_dir) else str(path)


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a partial file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.parent / f"{PARTIAL_PREFIX}{path.name}"
    partial.write_text(text)
    os.replace(partial, path)


def write_manifest(path: Path, manifest: dict[str, Any]) -> None:
    """``manifest.json``, atomically; values JSON cannot hold (NaN, infinity) become null."""
    write_text_atomic(path, dumps(manifest))
