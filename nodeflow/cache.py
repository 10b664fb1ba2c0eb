"""The batch cache: node outputs stored under a key of what produced them.

The key of a node hashes its type name, the source code of the module that
defines it, its ``version`` attribute, its validated parameters, the size and
modification time of its static files, its ``cache_token()`` and the keys of
its upstream nodes. Changing one node's parameters therefore changes its key
and every key downstream of it, and nothing else; code edits invalidate the
edited node type. Helpers that live in other modules are not hashed: bump the
node's ``version`` when such a change alters its results.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import pickle
import sys
from functools import cache
from pathlib import Path
from typing import Any

from nodeflow.node import Node


def default_cache_dir() -> Path:
    """``$NODEFLOW_CACHE``, else ``~/.cache/nodeflow``."""
    env = os.environ.get("NODEFLOW_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "nodeflow"


@cache
def code_hash(cls: type[Node]) -> str:
    """Hash of the source file that defines ``cls`` (its class source if not a file)."""
    try:
        path = inspect.getsourcefile(cls)
        data = Path(path).read_bytes() if path else inspect.getsource(cls).encode()
    except (OSError, TypeError):
        data = cls.__qualname__.encode()
    return hashlib.sha256(data).hexdigest()[:16]


def file_token(path: Any) -> list:
    """Identity of a file for cache keys: path, size and mtime in ns."""
    try:
        st = Path(path).stat()
        return [str(path), st.st_size, st.st_mtime_ns]
    except (OSError, TypeError):
        return [str(path)]


def digest(obj: Any) -> str:
    """SHA-256 of a JSON-serialisable description."""
    text = json.dumps(obj, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class Cache:
    """A folder of pickled node outputs, one file per key, written atomically."""

    def __init__(self, root: str | Path | None = None):
        self.root = Path(root) if root is not None else default_cache_dir()

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.pkl"

    def get(self, key: str) -> Any | None:
        """The stored value, or None when absent or unreadable (then it is removed)."""
        path = self._path(key)
        if not path.is_file():
            return None
        try:
            with path.open("rb") as fh:
                return pickle.load(fh)
        except Exception:
            path.unlink(missing_ok=True)
            return None

    def put(self, key: str, value: Any) -> bool:
        """Store ``value``; return False (and warn) if it cannot be pickled or written."""
        path = self._path(key)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tmp.open("wb") as fh:
                pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
            return True
        except Exception as exc:
            tmp.unlink(missing_ok=True)
            print(f"warning: could not cache a result ({exc}); it will be recomputed next time",
                  file=sys.stderr)
            return False
