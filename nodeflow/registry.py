"""The registry of node types, fed by entry points and by ``register``.

A package adds node types by declaring an entry point in the group
``nodeflow.nodes`` whose value is a module (the classes listed in its
``__nodeflow_nodes__``, else every :class:`Node` subclass defined in it, are
registered) or a single node class::

    [project.entry-points."nodeflow.nodes"]
    mynodes = "mypackage.nodes"

Entry points are loaded once, on first look-up.
"""

from __future__ import annotations

import importlib.metadata
import inspect
import sys
from types import ModuleType

from nodeflow.node import Node, Source

ENTRY_POINT_GROUP = "nodeflow.nodes"
_BASES = {Node, Source}


class RegistryError(Exception):
    """Two node classes claim the same type name."""


class Registry:
    """Maps type names to node classes."""

    def __init__(self, use_entry_points: bool = True):
        self._types: dict[str, type[Node]] = {}
        self._use_entry_points = use_entry_points
        self._loaded = not use_entry_points
        self.plugin_errors: list[str] = []

    def register(self, cls: type[Node]) -> type[Node]:
        """Register a node class under its ``type_name``; usable as a decorator."""
        if not (inspect.isclass(cls) and issubclass(cls, Node)) or cls in _BASES:
            raise TypeError(f"{cls!r} is not a node class")
        existing = self._types.get(cls.type_name)
        if existing is not None and existing is not cls and _qualified(existing) != _qualified(cls):
            raise RegistryError(
                f"node type '{cls.type_name}' is defined twice: "
                f"{_qualified(existing)} and {_qualified(cls)}"
            )
        self._types[cls.type_name] = cls
        return cls

    def register_module(self, module: ModuleType) -> None:
        """Register ``module.__nodeflow_nodes__``, or every node class defined (not imported) in it."""
        listed = getattr(module, "__nodeflow_nodes__", None)
        if listed is not None:
            for cls in listed:
                self.register(cls)
            return
        for _, obj in inspect.getmembers(module, inspect.isclass):
            defined_here = obj.__module__ == module.__name__ and not obj.__name__.startswith("_")
            if issubclass(obj, Node) and obj not in _BASES and defined_here:
                self.register(obj)

    def _load_entry_points(self) -> None:
        self._loaded = True
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                obj = ep.load()
                if isinstance(obj, ModuleType):
                    self.register_module(obj)
                else:
                    self.register(obj)
            except Exception as exc:  # a broken plugin must not take the others down
                message = f"node plugin '{ep.name}' ({ep.value}) failed to load: {exc}"
                self.plugin_errors.append(message)
                print(f"warning: {message}", file=sys.stderr)

    def _ensure_loaded(self) -> None:
        if not self._loaded:
            self._load_entry_points()

    def get(self, name: str) -> type[Node] | None:
        """The class registered as ``name``, or None."""
        self._ensure_loaded()
        return self._types.get(name)

    def names(self) -> list[str]:
        """All registered type names, sorted."""
        self._ensure_loaded()
        return sorted(self._types)

    def __contains__(self, name: str) -> bool:
        return self.get(name) is not None


class OverlayRegistry(Registry):
    """A registry that knows some extra types on top of another one (for one run or one check)."""

    def __init__(self, base: Registry, extra: dict[str, type[Node]]):
        super().__init__(use_entry_points=False)
        self._base, self._types = base, dict(extra)

    def get(self, name: str) -> type[Node] | None:
        return self._types.get(name) or self._base.get(name)

    def names(self) -> list[str]:
        return sorted({*self._types, *self._base.names()})


def _qualified(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


REGISTRY = Registry()
register = REGISTRY.register
