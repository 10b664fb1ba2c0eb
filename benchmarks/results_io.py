"""Writing a benchmark's figures: the JSON file its ``--json`` option names."""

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
