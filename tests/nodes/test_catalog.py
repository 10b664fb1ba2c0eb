"""Every node class defined in a node module of ``nodeflow_capture`` is registered through the catalog."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import nodeflow_capture
from nodeflow_capture import catalog

from nodeflow.node import Node, Source


def test_every_node_class_is_in_the_catalog():
    found: set[type] = set()
    for info in pkgutil.iter_modules(nodeflow_capture.__path__):
        if info.ispkg:
            continue
        module = importlib.import_module(f"nodeflow_capture.{info.name}")
        found |= {obj for _, obj in inspect.getmembers(module, inspect.isclass)
                  if issubclass(obj, Node) and obj not in (Node, Source)
                  and obj.__module__ == module.__name__}
    bases = {base for cls in found for base in cls.__mro__[1:] if base in found}
    assert found - bases == set(catalog.__nodeflow_nodes__)
