"""The registry: entry points, modules, duplicate names."""

from __future__ import annotations

import importlib.metadata
import types

import pytest

from nodeflow import REGISTRY, stdlib
from nodeflow.node import Node
from nodeflow.registry import Registry, RegistryError


def test_stdlib_is_registered_through_its_entry_point():
    assert {"Counter", "Affine", "Add", "CsvWriter"} <= set(REGISTRY.names())


def test_a_third_party_entry_point_adds_nodes(monkeypatch):
    plugin = types.ModuleType("fake_plugin")

    class Doubler(Node):
        """Doubles."""

    Doubler.__module__ = "fake_plugin"
    plugin.Doubler = Doubler

    class FakeEntryPoint:
        name, value = "fake", "fake_plugin"

        def load(self):
            return plugin

    class BrokenEntryPoint:
        name, value = "broken", "broken_plugin"

        def load(self):
            raise ImportError("No module named 'broken_plugin'")

    monkeypatch.setattr(importlib.metadata, "entry_points",
                        lambda group: [FakeEntryPoint(), BrokenEntryPoint()])
    reg = Registry()
    assert reg.get("Doubler") is Doubler
    assert reg.plugin_errors and "broken_plugin" in reg.plugin_errors[0]


def test_two_classes_with_one_name_are_refused():
    reg = Registry(use_entry_points=False)
    reg.register_module(stdlib)

    class Counter(Node):
        """Another Counter."""

    with pytest.raises(RegistryError, match="defined twice"):
        reg.register(Counter)


def test_a_stray_nodes_py_in_the_working_folder_does_not_hide_the_node_types(tmp_path):
    import subprocess
    import sys

    (tmp_path / "nodes.py").write_text("raise RuntimeError('a user module called nodes')\n")
    (tmp_path / "viewer.py").write_text("raise RuntimeError('and one called viewer')\n")
    code = ("import nodeflow; from nodeflow import REGISTRY; "
            "print(len(REGISTRY.names()), 'LMMeshTracker' in REGISTRY, REGISTRY.plugin_errors)")
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          check=True)
    reference = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout == reference.stdout and done.stdout.split()[1:3] == ["True", "[]"], done.stdout
    assert "warning" not in done.stderr
