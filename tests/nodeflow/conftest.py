"""Test node types and helpers shared by the framework tests."""

from __future__ import annotations

import textwrap
from collections import Counter as Tally
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel, Field

from nodeflow import stdlib
from nodeflow.graph import load_graph
from nodeflow.node import Node, Source
from nodeflow.ports import Array, Input, Output, Static, Value
from nodeflow.registry import Registry

EXECUTIONS: Tally = Tally()


class Ticks(Source):
    """Emit ``value = [t]`` (float64) at the listed timestamps."""

    class Params(BaseModel):
        timestamps: list[int] = Field(default_factory=lambda: list(range(10)))

    value = Output(Array(("N",), "float64"))

    def packets(self):
        for t in self.params.timestamps:
            EXECUTIONS[self.id] += 1
            yield t, {"value": np.array([float(t)])}


class Counted(Node):
    """Affine map that counts its executions (per node id) in EXECUTIONS."""

    class Params(BaseModel):
        gain: float = 1.0

    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def process(self, timestamp, x):
        EXECUTIONS[self.id] += 1
        return {"y": x * self.params.gain}


class FailAt(Node):
    """Raise ValueError at timestamp ``at``; pass x through otherwise."""

    class Params(BaseModel):
        at: int = 3

    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def process(self, timestamp, x):
        if timestamp == self.params.at:
            raise ValueError(f"bad packet at {timestamp}")
        return {"y": x}


class Points(Node):
    """Emits (N,2) float32 points."""

    x = Input(Array((...,), "float64"))
    points = Output(Array(("N", 2), "float32"))

    def process(self, timestamp, x):
        return {"points": np.zeros((4, 2), np.float32) + x[0]}


class Mesh3(Node):
    """Wants (V,3) float32 vertices."""

    vertices = Input(Array(("V", 3), "float32"))
    y = Output(Value(float))

    def process(self, timestamp, vertices):
        return {"y": float(vertices.sum())}


class Stateful(Node):
    """Emits how many packets it has seen since the last reset."""

    x = Input(Array((...,), "float64"))
    n = Output(Value(int))

    def open(self):
        self.seen = 0

    def reset(self):
        self.seen = 0

    def process(self, timestamp, x):
        self.seen += 1
        return {"n": self.seen}


class BadOutput(Node):
    """Returns float32 where float64 is declared."""

    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def process(self, timestamp, x):
        return {"y": x.astype(np.float32)}


class Sum2(Node):
    """a + b, both required."""

    a = Input(Array((...,), "float64"))
    b = Input(Array((...,), "float64"))
    out = Output(Array((...,), "float64"))

    def process(self, timestamp, a, b):
        return {"out": a + b}


LOADS: Tally = Tally()


def load_scale(path: str) -> float:
    LOADS[path] += 1
    return float(Path(path).read_text())


class StaticScale(Node):
    """Multiplies by a factor read from a static file."""

    factor = Static(load_scale, description="a file holding one number")
    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def process(self, timestamp, x):
        return {"y": x * self.static["factor"]}


LIFECYCLE: list[tuple[str, str]] = []


class Lifecycle(Node):
    """Passes ``x`` through and records its ``open``/``close`` calls in LIFECYCLE."""

    class Params(BaseModel):
        fail_open: bool = False

    x = Input(Array((...,), "float64"))
    y = Output(Array((...,), "float64"))

    def open(self):
        LIFECYCLE.append(("open", self.id))
        if self.params.fail_open:
            raise RuntimeError("cannot open")

    def process(self, timestamp, x):
        return {"y": x}

    def close(self):
        LIFECYCLE.append(("close", self.id))


TEST_NODES = [Lifecycle, StaticScale, Sum2, Ticks, Counted, FailAt, Points, Mesh3, Stateful, BadOutput]


@pytest.fixture
def registry() -> Registry:
    reg = Registry(use_entry_points=False)
    reg.register_module(stdlib)
    for cls in TEST_NODES:
        reg.register(cls)
    return reg


@pytest.fixture(autouse=True)
def _reset_executions():
    EXECUTIONS.clear()
    LIFECYCLE.clear()
    yield


@pytest.fixture
def write(tmp_path: Path):
    """Write a dedented YAML text to a file under tmp_path and return its path."""

    def _write(text: str, name: str = "graph.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip())
        return path

    return _write


@pytest.fixture
def load(registry):
    def _load(path, **kw):
        return load_graph(path, registry=registry, **kw)

    return _load
