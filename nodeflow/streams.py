"""The packets of one port over a whole clip, kept on disk when they are large (batch mode).

A batch run holds every port's packets until their last consumer has run;
held in memory, a clip's frames (and the gray images and gradients nodes
cache on them) would grow with its length — 6.5 MiB a frame at 640x480. A
:class:`Stream` therefore pickles each packet larger than
``SPILL_BYTES`` into a temporary file (``.spill-*.bin`` in the run folder)
and keeps only its offset; reading one back unpickles it. Small packets
(points, scalars) stay in memory. The file goes when the stream does.

Streams go into the batch cache as they are: :class:`nodeflow.cache.Cache`
copies a stream's file beside the cache entry instead of loading it.
"""

from __future__ import annotations

import os
import pickle
import tempfile
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

SPILL_BYTES = 64 * 1024


class _OnDisk:
    """Where a spilled packet lies in its stream's file."""

    __slots__ = ("length", "offset")

    def __init__(self, offset: int, length: int):
        self.offset, self.length = offset, length


class SpilledValues(Sequence):
    """A list of packets whose large members live in a file; indexable and iterable.

    Parameters
    ----------
    folder : Path or None
        Where the file is created (the system's temporary folder when None).
    """

    def __init__(self, folder: Path | None = None):
        self._items: list[Any] = []
        self._file: Any = None
        self._folder = folder
        self.path: Path | None = None
        self._size = 0
        self._finalizer: weakref.finalize | None = None

    @classmethod
    def attach(cls, path: Path | None, items: list[Any]) -> SpilledValues:
        """A read-only view of an existing file (a cache entry; not removed), or of items alone."""
        view = cls()
        view.path, view._items = (Path(path) if path is not None else None), items
        return view

    def append(self, value: Any) -> None:
        if value is None or (isinstance(value, np.ndarray) and value.nbytes < SPILL_BYTES):
            self._items.append(value)
            return
        data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        if len(data) < SPILL_BYTES:
            self._items.append(value)
            return
        if self._file is None:
            fd, name = tempfile.mkstemp(prefix=".spill-", suffix=".bin",
                                        dir=self._folder if self._folder else None)
            self._file = os.fdopen(fd, "w+b")
            self.path = Path(name)
            self._finalizer = weakref.finalize(self, _remove, self._file, self.path)
        self._file.seek(self._size)
        self._file.write(data)
        self._items.append(_OnDisk(self._size, len(data)))
        self._size += len(data)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index: int) -> Any:  # type: ignore[override]
        item = self._items[index]
        if not isinstance(item, _OnDisk):
            return item
        if self._file is not None:
            self._file.flush()
            data = os.pread(self._file.fileno(), item.length, item.offset)
        else:
            with open(self.path, "rb") as fh:
                fh.seek(item.offset)
                data = fh.read(item.length)
        return pickle.loads(data)

    def __iter__(self) -> Iterator[Any]:
        for i in range(len(self._items)):
            yield self[i]

    def spilled(self) -> bool:
        """Whether some packets are in the file."""
        return self.path is not None

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def items(self) -> list[Any]:
        """The in-memory entries (packets, or markers of where a spilled one lies)."""
        return self._items


def _remove(handle: Any, path: Path) -> None:
    handle.close()
    path.unlink(missing_ok=True)


class Stream:
    """The packets of one port over a clip: increasing timestamps and their values.

    Parameters
    ----------
    folder : Path or None
        Where large packets are spilled (see the module docstring).
    """

    def __init__(self, folder: Path | None = None):
        self.timestamps: list[int] = []
        self.values: SpilledValues = SpilledValues(folder)

    def append(self, timestamp: int, value: Any) -> None:
        self.timestamps.append(timestamp)
        self.values.append(value)

    def index(self) -> dict[int, int]:
        """Timestamp → position of its packet."""
        return {t: i for i, t in enumerate(self.timestamps)}

    def __len__(self) -> int:
        return len(self.timestamps)


class StreamLookup:
    """Packets of a stream by timestamp, read on demand."""

    def __init__(self, stream: Stream):
        self.stream = stream
        self._index = stream.index()

    def get(self, timestamp: int) -> Any:
        i = self._index.get(timestamp)
        return None if i is None else self.stream.values[i]
