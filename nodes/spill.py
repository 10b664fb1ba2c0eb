"""Per-frame arrays spilled to disk while a run streams, so memory stays flat."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


def spill_folder(out_dir: Path | None) -> Path:
    """The run folder (created) or, without one, the system's temporary folder."""
    if out_dir is None:
        return Path(tempfile.gettempdir())
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir


class SpillArray:
    """Append equally shaped rows to a temporary file; read them back as one array.

    Parameters
    ----------
    folder : Path
        Where the temporary file lives (removed by :meth:`close`).
    dtype : numpy dtype
    """

    def __init__(self, folder: Path, dtype: np.dtype | str):
        self.dtype = np.dtype(dtype)
        fd, name = tempfile.mkstemp(prefix=".spill-", suffix=".bin", dir=folder)
        self._file = os.fdopen(fd, "wb")
        self.path = Path(name)
        self.shape: tuple[int, ...] | None = None
        self.rows = 0

    def append(self, row: np.ndarray) -> None:
        row = np.ascontiguousarray(row, self.dtype)
        if self.shape is None:
            self.shape = row.shape
        elif row.shape != self.shape:
            raise ValueError(f"row of shape {row.shape} after rows of shape {self.shape}")
        self._file.write(row.tobytes())
        self.rows += 1

    def read(self) -> np.ndarray:
        """All rows as a (rows, *shape) memory-mapped array (empty if nothing was appended)."""
        self._file.flush()
        if self.rows == 0 or self.shape is None:
            return np.zeros((0,), self.dtype)
        return np.memmap(self.path, self.dtype, "r", shape=(self.rows, *self.shape))

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
        self.path.unlink(missing_ok=True)
