"""The run manifest: what ran, with what, how long, and what it wrote (``manifest.json``)."""

from __future__ import annotations

import importlib.metadata
import json
import platform
import re
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from nodeflow import __version__
from nodeflow.validate import CompiledGraph


def package_versions() -> dict[str, str]:
    """Versions of Python, nodeflow and every installed dependency of nodeflow."""
    versions = {"python": platform.python_version(), "nodeflow": __version__}
    try:
        requirements = importlib.metadata.requires("nodeflow") or []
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
                   report: list[str] | None = None) -> dict[str, Any]:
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
        "outputs": [str(p.relative_to(out_dir)) if p.is_relative_to(out_dir) else str(p)
                    for p in written],
    }


def write_manifest(path: Path, manifest: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(manifest, indent=2, default=str))
