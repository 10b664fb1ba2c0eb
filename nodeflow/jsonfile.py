"""JSON that other tools can read: no bare NaN or Infinity (``null`` instead)."""

from __future__ import annotations

import json
import math
from typing import Any


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (also numpy scalars) replaced by None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if getattr(value, "ndim", None) == 0 and hasattr(value, "item"):
        return json_safe(value.item())
    return value


def dumps(value: Any, indent: int | None = 2) -> str:
    """JSON text of ``value`` with non-finite numbers as ``null`` (strictly valid JSON)."""
    return json.dumps(json_safe(value), indent=indent, default=str, allow_nan=False)
