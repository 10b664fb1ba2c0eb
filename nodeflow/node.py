"""The node contract: typed ports, a pydantic ``Params`` model, a lifecycle.

A node type is a class. Its ports are class attributes (:class:`Input`,
:class:`Output`, :class:`Static`), its parameters a pydantic model named
``Params``. The validator, ``nodeflow nodes``, the JSON Schema and the graph
drawing all read this contract; nothing is declared twice.

Lifecycle, driven by the scheduler:

``open()``
    once, after ``self.params``, ``self.static`` and ``self.run`` are set.
``process(timestamp, **inputs)``
    once per timestamp at which all required inputs have packets; returns a
    dict ``{output_port: value}`` (a missing port or a ``None`` value means
    "nothing emitted at this timestamp"), or ``None`` for nothing at all.
``process_batch(timestamps, inputs)``
    optional vectorised form over a whole clip (batch mode); the default calls
    ``process`` per timestamp, so both modes give the same results.
``reset()``
    forget temporal state (stateful nodes override it).
``close()``
    once at the end, also after an error or Ctrl-C: flush files here. Both
    schedulers close exactly the nodes whose ``open()`` returned; a node whose
    ``open()`` raises cleans up after itself.

Examples
--------
>>> from pydantic import BaseModel, Field
>>> class Scale(Node):
...     '''Multiply an array by a factor.'''
...     class Params(BaseModel):
...         factor: float = Field(2.0, description="multiplier")
...     x = Input(Array(("N",), "float64"))
...     y = Output(Array(("N",), "float64"))
...     def process(self, timestamp, x):
...         return {"y": x * self.params.factor}
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict

from nodeflow.errors import UserError
from nodeflow.ports import Input, Output, Static


class NoParams(BaseModel):
    """The parameters of a node that takes none."""

    model_config = ConfigDict(extra="forbid")


@dataclass
class RunContext:
    """What a node may know about the run it is part of.

    Attributes
    ----------
    out_dir : Path or None
        Folder for the run's outputs (``-o``); None when the run writes no files.
    mode : str
        ``"stream"`` or ``"batch"``.
    written : list of Path
        Files that nodes reported writing; listed in the run manifest.
    report : list of str
        Lines nodes want the user to see at the end of the run (accuracy,
        warnings); printed by ``nodeflow run`` and kept in the manifest.
    """

    out_dir: Path | None = None
    mode: str = "stream"
    written: list[Path] = field(default_factory=list)
    report: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.out_dir is not None:
            self.out_dir = Path(self.out_dir)

    def output_path(self, name: str | Path) -> Path:
        """Resolve ``name`` inside the output folder, create its parent, record it."""
        path = Path(name)
        if not path.is_absolute():
            if self.out_dir is None:
                raise UserError(f"'{name}' is a relative output path but the run has no -o folder")
            path = self.out_dir / path
        path.parent.mkdir(parents=True, exist_ok=True)
        if path not in self.written:
            self.written.append(path)
        return path


class Node:
    """Base class of every node type; see the module docstring for the contract."""

    type_name: ClassVar[str] = ""
    Params: ClassVar[type[BaseModel]] = NoParams
    cacheable: ClassVar[bool] = True
    version: ClassVar[str] = "1"
    is_source: ClassVar[bool] = False
    input_ports: ClassVar[dict[str, Input]] = {}
    output_ports: ClassVar[dict[str, Output]] = {}
    static_inputs: ClassVar[dict[str, Static]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "type_name" not in cls.__dict__:
            cls.type_name = cls.__name__
        found: dict[type, dict[str, Any]] = {Input: {}, Output: {}, Static: {}}
        for base in reversed(cls.__mro__):
            for name, value in vars(base).items():
                if type(value) in found:
                    found[type(value)][name] = replace(value, name=name)
        cls.input_ports = found[Input]
        cls.output_ports = found[Output]
        cls.static_inputs = found[Static]

    def __init__(
        self,
        node_id: str,
        params: BaseModel | None = None,
        static: dict[str, Any] | None = None,
        run: RunContext | None = None,
    ):
        self.id = node_id
        self.params = params if params is not None else self.Params()
        self.static = static or {}
        self.run = run or RunContext()

    def open(self) -> None:
        """Prepare for the first timestamp (load models, allocate buffers)."""

    def process(self, timestamp: int, **inputs: Any) -> dict[str, Any] | None:
        """Compute the outputs at one timestamp from the inputs at it."""
        raise NotImplementedError(f"{self.type_name} does not implement process()")

    def process_batch(
        self, timestamps: list[int], inputs: dict[str, list[Any]]
    ) -> dict[str, list[Any]]:
        """Compute a whole clip at once.

        Parameters
        ----------
        timestamps : list of int
            The timestamps at which the node runs, increasing.
        inputs : dict of str to list
            Per input port, the packets aligned with ``timestamps`` (``None``
            where an optional input had none).

        Returns
        -------
        dict of str to list
            Per output port, values aligned with ``timestamps`` (``None`` where
            nothing was emitted).
        """
        outputs: dict[str, list[Any]] = {name: [None] * len(timestamps) for name in self.output_ports}
        for i, ts in enumerate(timestamps):
            result = self.process(ts, **{name: values[i] for name, values in inputs.items()})
            for name, value in (result or {}).items():
                outputs[name][i] = value
        return outputs

    def reset(self) -> None:
        """Forget temporal state; the next timestamp is treated like the first."""

    def close(self) -> None:
        """Release resources and flush outputs; also called after errors."""

    def cache_token(self) -> str:
        """Extra text for the batch cache key (e.g. the size and mtime of a file read)."""
        return ""

    @classmethod
    def doc_summary(cls) -> str:
        """First paragraph of the class docstring."""
        doc = inspect.getdoc(cls) or ""
        return doc.split("\n\n")[0].replace("\n", " ").strip()

    @classmethod
    def overrides_batch(cls) -> bool:
        """Whether the class has its own vectorised ``process_batch``."""
        return cls.process_batch is not Node.process_batch


class Source(Node):
    """A node without inputs that produces timestamped packets.

    Subclasses implement :meth:`packets`. A live source (a camera) produces at
    its own pace and the scheduler applies a flow limiter to it; a file source
    is pulled when the graph is ready for the next packet.
    """

    is_source: ClassVar[bool] = True

    @property
    def live(self) -> bool:
        """Whether packets arrive at the source's own pace (a camera) rather than on demand."""
        return False

    def packets(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """Yield ``(timestamp, {port: value})`` with strictly increasing timestamps."""
        raise NotImplementedError(f"{self.type_name} does not implement packets()")

    def length(self) -> int | None:
        """Number of packets if known in advance (for progress bars)."""
        return None
