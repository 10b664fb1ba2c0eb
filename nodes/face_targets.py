"""What the target nodes (CartoonTarget, HeadTarget) share: emitting a target once, the cache token.

A target is loaded when the graph opens (so a bad file fails before any
frame is read) and emitted with the first frame; consumers hold it with
``target.target@latest``.
"""

from __future__ import annotations

import json
from typing import Any

from nodeflow_capture.types import FRAME, Frame

from nodeflow.cache import file_token
from nodeflow.node import Node
from nodeflow.ports import Input


def files_token(*files: str | None) -> str:
    """Cache token of the given input files (path, size, mtime); None entries are skipped."""
    return json.dumps([file_token(p) for p in files if p])


class OnceTarget(Node):
    """A node that loads a target in ``open`` (``load()``) and emits it on the first frame."""

    frame = Input(FRAME, description="frames (the first one carries the target)")

    def open(self) -> None:
        self._target = self.load()
        self._sent = False

    def reset(self) -> None:
        self._sent = False

    def process(self, timestamp: int, frame: Frame) -> dict[str, Any] | None:
        if self._sent:
            return None
        self._sent = True
        return {"target": self._target}
