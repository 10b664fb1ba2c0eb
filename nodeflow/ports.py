"""Port types: what a port carries, checked when a graph loads and on packets.

A port type is data, like GStreamer caps: the validator compares an output's
type with the input it feeds, ``nodeflow nodes`` prints it, and the runner
checks the first packet of every port against it (every packet in strict mode).

Examples
--------
>>> Array(("N", 2), "float32")
Array((N,2) float32)
>>> Array(("N", 2)).mismatch(Array(("M", 3)))
'dimension 2 is 2 here but 3 there'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

Dim = int | str


class PortType:
    """Base of port types. Subclasses say what they accept and how they print."""

    def describe(self) -> str:
        raise NotImplementedError

    def mismatch(self, downstream: PortType) -> str | None:
        """Why packets of this (output) type cannot feed ``downstream``, or None."""
        if isinstance(downstream, AnyType) or isinstance(self, AnyType):
            return None
        if type(self) is not type(downstream):
            return f"{self.describe()} cannot feed {downstream.describe()}"
        return self._mismatch_same_kind(downstream)

    def _mismatch_same_kind(self, downstream: PortType) -> str | None:
        return None

    def check(self, value: Any) -> str | None:
        """Why ``value`` is not a packet of this type, or None when it is."""
        raise NotImplementedError

    def json_schema(self) -> dict:
        """A short description used in the generated graph JSON Schema."""
        return {"description": self.describe()}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.describe()})"


@dataclass(frozen=True, repr=False)
class AnyType(PortType):
    """Accepts every packet."""

    def describe(self) -> str:
        return "any"

    def check(self, value: Any) -> str | None:
        return None


@dataclass(frozen=True, repr=False)
class Array(PortType):
    """A numpy array with a shape pattern and an optional dtype.

    Parameters
    ----------
    shape : tuple of int, str or ``...``
        Each entry is a fixed size (int), a named free size (str, e.g. ``"N"``;
        repeated names must agree within one array) or one ``...`` standing
        for any number of dimensions.
    dtype : str or None
        Required dtype (``"float32"``); None accepts any.
    """

    shape: tuple = ()
    dtype: str | None = None

    def __post_init__(self) -> None:
        if sum(d is Ellipsis for d in self.shape) > 1:
            raise ValueError("an Array shape may contain '...' at most once")
        if self.dtype is not None:
            object.__setattr__(self, "dtype", np.dtype(self.dtype).name)

    def describe(self) -> str:
        dims = ",".join("..." if d is Ellipsis else str(d) for d in self.shape)
        return f"({dims}) {self.dtype or 'any dtype'}"

    def _split(self) -> tuple[list, list]:
        """Dims before and after ``...``; without ``...`` both are the whole shape."""
        if Ellipsis in self.shape:
            i = self.shape.index(Ellipsis)
            return list(self.shape[:i]), list(self.shape[i + 1 :])
        return list(self.shape), list(self.shape)

    def _mismatch_same_kind(self, downstream: PortType) -> str | None:
        assert isinstance(downstream, Array)
        if self.dtype and downstream.dtype and self.dtype != downstream.dtype:
            return f"dtype is {self.dtype} here but {downstream.dtype} there"
        a, b = self.shape, downstream.shape
        if Ellipsis not in a and Ellipsis not in b:
            if len(a) != len(b):
                return f"{len(a)} dimensions here but {len(b)} there"
            for i, (x, y) in enumerate(zip(a, b, strict=True), start=1):
                if isinstance(x, int) and isinstance(y, int) and x != y:
                    return f"dimension {i} is {x} here but {y} there"
            return None
        (lead_a, trail_a), (lead_b, trail_b) = self._split(), downstream._split()
        pairs = [("leading", x, y) for x, y in zip(lead_a, lead_b, strict=False)]
        pairs += [("trailing", x, y) for x, y in zip(trail_a[::-1], trail_b[::-1], strict=False)]
        for where, x, y in pairs:
            if isinstance(x, int) and isinstance(y, int) and x != y:
                return f"{where} dimension is {x} here but {y} there"
        return None

    def check(self, value: Any) -> str | None:
        if not isinstance(value, np.ndarray):
            return f"expected a numpy array {self.describe()}, got {type(value).__name__}"
        if self.dtype and value.dtype.name != self.dtype:
            return f"expected dtype {self.dtype}, got {value.dtype.name}"
        if Ellipsis in self.shape:
            i = self.shape.index(Ellipsis)
            head, tail = list(self.shape[:i]), list(self.shape[i + 1 :])
            if value.ndim < len(head) + len(tail):
                return f"expected shape {self.describe()}, got {value.shape}"
        else:
            head, tail = list(self.shape), []
            if value.ndim != len(head):
                return f"expected shape {self.describe()}, got {value.shape}"
        actual = list(value.shape[: len(head)]) + list(value.shape[value.ndim - len(tail) :])
        named: dict[str, int] = {}
        for want, got in zip(head + tail, actual, strict=True):
            if isinstance(want, int) and want != got:
                return f"expected shape {self.describe()}, got {value.shape}"
            if isinstance(want, str) and named.setdefault(want, got) != got:
                return f"expected shape {self.describe()} ({want} must agree), got {value.shape}"
        return None

    def json_schema(self) -> dict:
        return {"description": f"array {self.describe()}"}


@dataclass(frozen=True, repr=False)
class Value(PortType):
    """A Python object of a given class (a scalar, a record dataclass, a dict).

    Compatibility: an output of class ``A`` can feed an input expecting ``B``
    when ``A`` is ``B`` or a subclass of it.
    """

    cls: type | tuple = object

    def _classes(self) -> tuple:
        return self.cls if isinstance(self.cls, tuple) else (self.cls,)

    def describe(self) -> str:
        return " | ".join(c.__name__ for c in self._classes())

    def _mismatch_same_kind(self, downstream: PortType) -> str | None:
        assert isinstance(downstream, Value)
        wanted = downstream._classes()
        if all(any(issubclass(c, w) for w in wanted) for c in self._classes()):
            return None
        return f"{self.describe()} cannot feed {downstream.describe()}"

    def check(self, value: Any) -> str | None:
        if isinstance(value, self._classes()):
            return None
        return f"expected {self.describe()}, got {type(value).__name__}"


ANY = AnyType()


@dataclass(frozen=True)
class Input:
    """An input port, declared as a class attribute of a node.

    Parameters
    ----------
    type : PortType
        What the port accepts.
    optional : bool
        An optional input may be left unconnected; the node then receives
        ``None``, as it does at a timestamp where the upstream emitted nothing.
        A node runs at a timestamp when all its required inputs have packets.
    description : str
        One line for ``nodeflow nodes`` and the schema.
    """

    type: PortType = ANY
    optional: bool = False
    description: str = ""
    name: str = field(default="", compare=False)


@dataclass(frozen=True)
class Output:
    """An output port, declared as a class attribute of a node."""

    type: PortType = ANY
    description: str = ""
    name: str = field(default="", compare=False)


@dataclass(frozen=True)
class Static:
    """A static input: a file loaded once when the graph opens (calibration, a model).

    Parameters
    ----------
    loader : callable
        ``loader(path) -> object``; its exceptions become a clear error naming
        the node, the static input and the file.
    optional : bool
        Whether the graph may leave it out (the node then gets ``None``).
    description : str
        One line for ``nodeflow nodes``.
    """

    loader: Any
    optional: bool = False
    description: str = ""
    name: str = field(default="", compare=False)
