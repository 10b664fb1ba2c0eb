"""Where the shared third-party data lives (annotated faces, clips, 3D models).

``$NODEFLOW_DATA`` if set, else ``../shared/data`` beside the repository.
The data is read-only and never copied into the project.
"""

from __future__ import annotations

import os
from pathlib import Path


def shared_data_dir() -> Path | None:
    """The data folder, or None when it is not there."""
    env = os.environ.get("NODEFLOW_DATA")
    path = Path(env) if env else Path(__file__).resolve().parents[1].parent / "shared" / "data"
    return path if path.is_dir() else None
