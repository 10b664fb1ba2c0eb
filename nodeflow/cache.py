"""The batch cache: node outputs stored under a key of what produced them.

The key of a node hashes its type name, its code (the source of the module
that defines it and of every module of the same top-level package that this
module imports, directly or through others — :func:`module_closure`), its
``version`` attribute, its validated parameters, the size and modification
time of its static files, its ``cache_token()`` (data files it reads) and the
keys of its upstream nodes. Changing one node's parameters therefore changes
its key and every key downstream of it, and nothing else; an edit to a helper
module invalidates every node type that depends on it, and only those.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import json
import os
import pickle
import shutil
import sys
from functools import cache
from pathlib import Path
from typing import Any

from nodeflow.node import Node
from nodeflow.streams import SpilledValues


def default_cache_dir() -> Path:
    """``$NODEFLOW_CACHE``, else ``~/.cache/nodeflow``."""
    env = os.environ.get("NODEFLOW_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "nodeflow"


def _module_file(name: str) -> Path | None:
    """The source file of module ``name`` (None for a namespace, a built-in or a missing one)."""
    module = sys.modules.get(name)
    path = getattr(module, "__file__", None) if module is not None else None
    if path is None:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            return None
        path = spec.origin if spec is not None and spec.has_location else None
    return Path(path) if path and path.endswith(".py") else None


def _imported_names(source: str, module: str, is_package: bool) -> set[str]:
    """Names of the modules an ``import`` or ``from`` statement anywhere in ``source`` may load.

    ``from a.b import c`` yields ``a.b`` and ``a.b.c`` (``c`` may be a module);
    relative imports are resolved against ``module``.
    """
    package = module if is_package else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parent = ".".join(parts[: len(parts) - node.level + 1])
                base = f"{parent}.{base}" if base else parent
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return names


@cache
def module_closure(module: str) -> tuple[tuple[str, Path], ...]:
    """``module`` and every module of its top-level package it imports, transitively, with their files.

    Imports are read from the source (also those inside functions), so
    nothing is imported to find them; parent packages (``__init__``) of a
    module count as dependencies too, since importing the module runs them.
    """
    root = module.split(".")[0]
    seen: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen or name.split(".")[0] != root:
            continue
        path = _module_file(name)
        if path is None:
            continue
        seen[name] = path
        parents = [".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)]
        todo.extend(parents)
        todo.extend(_imported_names(path.read_text(encoding="utf-8"), name, path.name == "__init__.py"))
    return tuple(sorted(seen.items()))


@cache
def source_hash(path: Path) -> str:
    """SHA-256 (16 hex digits) of one source file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


@cache
def code_hash(cls: type[Node]) -> str:
    """Hash of the code ``cls`` runs: its module and that module's project-local import closure.

    A class whose module has no source file (defined interactively) is
    hashed by its own source, or its name.
    """
    closure = module_closure(cls.__module__)
    if closure:
        text = json.dumps([[name, source_hash(path)] for name, path in closure])
        return hashlib.sha256(text.encode()).hexdigest()[:16]
    try:
        data = inspect.getsource(cls).encode()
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

    def info(self) -> tuple[int, int]:
        """(entries, bytes on disk, their data files included)."""
        if not self.root.is_dir():
            return 0, 0
        files = [p for p in self.root.rglob("*") if p.is_file()]
        return sum(p.suffix == ".pkl" for p in files), sum(p.stat().st_size for p in files)

    def clear(self) -> tuple[int, int]:
        """Remove every entry; returns what :meth:`info` said before."""
        before = self.info()
        if self.root.is_dir():
            for sub in self.root.iterdir():
                if sub.is_dir() and len(sub.name) == 2:
                    shutil.rmtree(sub)
        return before

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f"{key}.pkl"

    def get(self, key: str) -> Any | None:
        """The stored value, or None when absent or unreadable (then it is removed)."""
        path = self._path(key)
        if not path.is_file():
            return None
        try:
            with path.open("rb") as fh:
                return _StreamUnpickler(fh, path.parent).load()
        except Exception:
            path.unlink(missing_ok=True)
            return None

    def put(self, key: str, value: Any) -> bool:
        """Store ``value``; return False (and warn) if it cannot be pickled or written.

        The file of a spilled stream (:class:`~nodeflow.streams.SpilledValues`)
        is linked (or copied) beside the entry rather than loaded into it.
        """
        path = self._path(key)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tmp.open("wb") as fh:
                _StreamPickler(fh, path.parent, key).dump(value)
            os.replace(tmp, path)
            return True
        except Exception as exc:
            tmp.unlink(missing_ok=True)
            print(f"warning: could not cache a result ({exc}); it will be recomputed next time",
                  file=sys.stderr)
            return False


class _StreamPickler(pickle.Pickler):
    """Pickles spilled streams by reference to a data file beside the cache entry."""

    def __init__(self, fh: Any, folder: Path, key: str):
        super().__init__(fh, protocol=pickle.HIGHEST_PROTOCOL)
        self.folder, self.key, self.count = folder, key, 0

    def persistent_id(self, obj: Any) -> Any:
        if not isinstance(obj, SpilledValues):
            return None
        name = None
        if obj.spilled():
            obj.flush()
            name = f"{self.key}.{self.count}.bin"
            self.count += 1
            target = self.folder / name
            target.unlink(missing_ok=True)
            try:
                os.link(obj.path, target)
            except OSError:
                shutil.copyfile(obj.path, target)
        return ("spilled", name, obj.items())


class _StreamUnpickler(pickle.Unpickler):
    def __init__(self, fh: Any, folder: Path):
        super().__init__(fh)
        self.folder = folder

    def persistent_load(self, pid: Any) -> Any:
        kind, name, items = pid
        if kind != "spilled":
            raise pickle.UnpicklingError(f"unknown reference {kind!r}")
        if name is not None and not (self.folder / name).is_file():
            raise pickle.UnpicklingError(f"cache data file {name} is missing")
        return SpilledValues.attach(self.folder / name if name else None, items)
