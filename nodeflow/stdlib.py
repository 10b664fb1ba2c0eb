"""Generic nodes that ship with the framework: sources, arithmetic, pacing, writers.

They know nothing about faces; they make small example graphs, tests and the
framework benchmark possible, and are useful glue in real graphs.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from nodeflow import jsonfile
from nodeflow.node import Node, Source
from nodeflow.ports import Array, Input, Output, Value

ANY_F64 = Array((...,), "float64")


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Counter(Source):
    """Emit ``count`` arrays filled with the frame index, at timestamps ``i * step``.

    With ``rate_hz > 0`` it behaves like a live camera: packets are produced at
    that rate whether or not the graph keeps up (the flow limiter decides what
    is dropped).

    YAML::

        src: {type: Counter, params: {count: 100, size: 4}}
    """

    class Params(_Params):
        count: int = Field(100, ge=0, description="number of packets")
        size: int = Field(1, ge=1, description="length of each array")
        step: int = Field(1, ge=1, description="timestamp increment between packets")
        rate_hz: float = Field(0.0, ge=0, description="live rate in packets/s; 0 = on demand")

    value = Output(Array(("N",), "float64"), "array of length size filled with the index")
    index = Output(Value(int), "the packet index 0..count-1")

    @property
    def live(self) -> bool:
        return self.params.rate_hz > 0

    def length(self) -> int:
        return self.params.count

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        p = self.params
        period = 1.0 / p.rate_hz if p.rate_hz > 0 else 0.0
        start = time.perf_counter()
        for i in range(p.count):
            if period:
                delay = start + i * period - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            yield i * p.step, {"value": np.full(p.size, float(i)), "index": i}


class Affine(Node):
    """``y = gain * x + offset``, elementwise (vectorised over a clip in batch mode)."""

    class Params(_Params):
        gain: float = Field(1.0, description="multiplier")
        offset: float = Field(0.0, description="added after scaling")

    x = Input(ANY_F64, description="any float64 array")
    y = Output(ANY_F64, description="same shape as x")

    def process(self, timestamp: int, x: np.ndarray) -> dict[str, Any]:
        return {"y": x * self.params.gain + self.params.offset}

    def process_batch(self, timestamps: list[int], inputs: dict[str, list]) -> dict[str, list]:
        xs = inputs["x"]
        if xs and all(x.shape == xs[0].shape for x in xs):
            ys = np.stack(xs) * self.params.gain + self.params.offset
            return {"y": list(ys)}
        return {"y": [x * self.params.gain + self.params.offset for x in xs]}


class Add(Node):
    """``out = a + b``; ``b`` is optional (missing counts as 0).

    Fed by its own output through a back edge it is a running sum::

        acc:
          type: Add
          inputs: {a: src.value, b: {from: acc.out, back_edge: true, initial: [0.0]}}
    """

    a = Input(ANY_F64)
    b = Input(ANY_F64, optional=True)
    out = Output(ANY_F64)

    def process(self, timestamp: int, a: np.ndarray, b: np.ndarray | None = None) -> dict:
        return {"out": a if b is None else a + b}


class Identity(Node):
    """Pass ``x`` through unchanged (a tee point, or a trivial node for benchmarks)."""

    x = Input()
    y = Output()

    def process(self, timestamp: int, x: Any) -> dict[str, Any]:
        return {"y": x}

    def process_batch(self, timestamps: list[int], inputs: dict[str, list]) -> dict[str, list]:
        return {"y": list(inputs["x"])}


class Sleep(Node):
    """Pass ``x`` through after sleeping: a stand-in for a slow node."""

    class Params(_Params):
        ms: float = Field(10.0, ge=0, description="time spent per packet, ms")

    x = Input()
    y = Output()

    def process(self, timestamp: int, x: Any) -> dict[str, Any]:
        time.sleep(self.params.ms / 1000.0)
        return {"y": x}


class Every(Node):
    """Emit ``x`` only at every ``k``-th packet, nothing otherwise (a decimator)."""

    class Params(_Params):
        k: int = Field(2, ge=1, description="keep one packet in k")

    x = Input()
    y = Output()

    def open(self) -> None:
        self._seen = 0

    def reset(self) -> None:
        self._seen = 0

    def process(self, timestamp: int, x: Any) -> dict[str, Any] | None:
        keep = self._seen % self.params.k == 0
        self._seen += 1
        return {"y": x} if keep else None


class CsvWriter(Node):
    """Write one CSV row per timestamp: the timestamp, then the flattened array.

    Rows are flushed as they are written, so an interrupted run keeps them.
    """

    cacheable = False

    class Params(_Params):
        path: str = Field("values.csv", description="output file, relative to the run folder")

    x = Input(ANY_F64)

    def open(self) -> None:
        self._file = self.run.output_path(self.params.path).open("w", newline="")
        self._writer = csv.writer(self._file)
        self._header = False

    def process(self, timestamp: int, x: np.ndarray) -> None:
        flat = np.ravel(x)
        if not self._header:
            self._writer.writerow(["timestamp", *(f"x{i}" for i in range(flat.size))])
            self._header = True
        self._writer.writerow([timestamp, *(repr(float(v)) for v in flat)])
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class NpzWriter(Node):
    """Collect ``x`` over the run and write ``timestamps`` and ``x`` (stacked) to an .npz.

    It holds the whole clip in memory until ``close()``; use CsvWriter for
    unbounded streams.
    """

    cacheable = False

    class Params(_Params):
        path: str = Field("values.npz", description="output file, relative to the run folder")

    x = Input(ANY_F64)

    def open(self) -> None:
        self._timestamps: list[int] = []
        self._values: list[np.ndarray] = []

    def process(self, timestamp: int, x: np.ndarray) -> None:
        self._timestamps.append(timestamp)
        self._values.append(x)

    def close(self) -> None:
        if self._values:
            np.savez(self.run.output_path(self.params.path),
                     timestamps=np.asarray(self._timestamps), x=np.stack(self._values))


class JsonSummary(Node):
    """Summarise a stream of arrays into a JSON file at the end of the run.

    Writes ``frames``, ``mean``, ``min``, ``max`` of all values, the per-frame
    mean (``per_frame``) and a histogram of the absolute values
    (``histogram: {edges, counts}``): what ``nodeflow ablate`` tables and plots.
    """

    cacheable = False

    class Params(_Params):
        path: str = Field("summary.json", description="output file, relative to the run folder")
        bins: int = Field(50, ge=1, description="histogram bins")

    x = Input(ANY_F64)

    def open(self) -> None:
        self._means: list[float] = []
        self._values: list[np.ndarray] = []

    def process(self, timestamp: int, x: np.ndarray) -> None:
        flat = np.ravel(np.asarray(x, np.float64))
        self._means.append(float(flat.mean()) if flat.size else float("nan"))
        self._values.append(flat)

    def close(self) -> None:
        if not self._values:
            return
        values = np.concatenate(self._values)
        counts, edges = np.histogram(np.abs(values), bins=self.params.bins)
        doc = {"frames": len(self._means), "mean": float(values.mean()), "min": float(values.min()),
               "max": float(values.max()), "per_frame": self._means,
               "histogram": {"edges": edges.tolist(), "counts": counts.tolist()}}
        self.run.output_path(self.params.path).write_text(jsonfile.dumps(doc, indent=1))
