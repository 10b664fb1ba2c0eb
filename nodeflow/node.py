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
import os
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict

from nodeflow.errors import UserError
from nodeflow.outdir import PARTIAL_PREFIX
from nodeflow.ports import Input, Output, Static


class NoParams(BaseModel):
    """The parameters of a node that takes none."""

    model_config = ConfigDict(extra="forbid")


@dataclass
class RunContext:
    """What a node may know about the run it is part of, and where its files go.

    Files are written atomically: :meth:`output_path` hands out a partial
    name beside the final one (``.partial.<name>``, the extension kept), and
    :meth:`commit` — called by the scheduler once the nodes are closed —
    renames every partial file to its final name, except the files of nodes
    that failed, which are removed and listed in ``discarded``. A file is in
    ``written`` only once it is complete.

    Attributes
    ----------
    out_dir : Path or None
        Folder for the run's outputs (``-o``); None when the run writes no files.
    mode : str
        ``"stream"`` or ``"batch"``.
    written : list of Path
        Files completed by the run; listed in the run manifest.
    report : list of str
        Lines nodes want the user to see at the end of the run (accuracy,
        warnings); printed by ``nodeflow run`` and kept in the manifest.
    owner : str or None
        The node this view of the run belongs to (see :meth:`for_node`).
    allow_outside : bool
        Let writers write outside ``out_dir`` (absolute or ``..`` paths).
    discarded : list of (Path, str)
        Files not written because their node failed, with the reason.
    """

    out_dir: Path | None = None
    mode: str = "stream"
    written: list[Path] = field(default_factory=list)
    report: list[str] = field(default_factory=list)
    owner: str | None = None
    allow_outside: bool = False
    discarded: list[tuple[Path, str]] = field(default_factory=list)
    pending: dict[Path, tuple[Path, str | None]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.out_dir is not None:
            self.out_dir = Path(self.out_dir)

    def for_node(self, node_id: str) -> RunContext:
        """The same run (shared lists), with the files it hands out owned by ``node_id``."""
        return replace(self, owner=node_id)

    def output_path(self, name: str | Path) -> Path:
        """The partial path to write ``name`` to (inside the output folder); its parent is created.

        Raises
        ------
        UserError
            When ``name`` is relative and the run has no folder, or leads
            outside the folder (absolute, ``..``) and ``allow_outside`` is off.
        """
        path = Path(name)
        if self.out_dir is None:
            if not path.is_absolute():
                raise UserError(f"'{name}' is a relative output path but the run has no -o folder")
            final = path
        else:
            final = self.out_dir / path
            inside = os.path.normpath(final).startswith(os.path.normpath(self.out_dir) + os.sep)
            if not inside and not self.allow_outside:
                raise UserError(f"output path '{name}' leads outside the output folder {self.out_dir}; "
                                "writers write inside -o (give a relative path without '..')")
        final.parent.mkdir(parents=True, exist_ok=True)
        partial = final.parent / f"{PARTIAL_PREFIX}{final.name}"
        self.pending[final] = (partial, self.owner)
        return partial

    def mark_failed(self, owner: str, reason: str) -> None:
        """Record that node ``owner`` failed: its files are discarded at :meth:`commit`."""
        self.failed.setdefault(owner, reason)

    def commit(self, discard: str | None = None) -> None:
        """Rename the complete partial files to their names; remove those of failed nodes.

        ``discard``: remove every file, with this reason (a run that failed
        before its first timestamp holds no result, only headers).
        """
        for final, (partial, owner) in list(self.pending.items()):
            failed = owner is not None and owner in self.failed
            if discard is not None or failed:
                if partial.exists():
                    partial.unlink()
                self.discarded.append((final, discard if discard is not None else
                                       f"node '{owner}' failed: {self.failed[owner]}"))
            elif partial.exists():
                os.replace(partial, final)
                if final not in self.written:
                    self.written.append(final)
        self.pending.clear()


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
