"""Per-frame arrays spilled to disk while a run streams, so memory stays flat."""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from nodeflow_capture.io.run_folder import FrameKeys

CHUNK_ROWS = 256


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

    def write_npy(self, fh: Any, columns: np.ndarray | None = None) -> None:
        """Write the rows as one ``.npy`` to a file object, ``CHUNK_ROWS`` rows at a time.

        ``columns`` selects entries of each row's first axis (e.g. the
        feature vertices) without loading the whole array.
        """
        self._file.flush()
        shape = self.shape or (0,)
        if columns is not None:
            shape = (len(columns), *shape[1:])
        header = {"descr": np.lib.format.dtype_to_descr(self.dtype), "fortran_order": False,
                  "shape": (self.rows, *shape)}
        np.lib.format.write_array_header_1_0(fh, header)
        if not self.rows:
            return
        row_items = int(np.prod(self.shape))
        with self.path.open("rb") as src:
            for start in range(0, self.rows, CHUNK_ROWS):
                n = min(CHUNK_ROWS, self.rows - start)
                block = np.fromfile(src, self.dtype, count=n * row_items).reshape(n, *self.shape)
                fh.write(np.ascontiguousarray(block if columns is None else block[:, columns]).tobytes())

    def view(self) -> np.ndarray:
        """The rows so far, (rows, *shape), as a read-only memory map of the file."""
        self._file.flush()
        if not self.rows:
            return np.zeros((0, *(self.shape or (0,))), self.dtype)
        return np.memmap(self.path, self.dtype, "r", shape=(self.rows, *self.shape))

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
        self.path.unlink(missing_ok=True)


class FrameLog:
    """A writer's per-frame bookkeeping: frame index, time, timestamp, and whether the frame had data."""

    def __init__(self) -> None:
        self._rows: list[tuple[int, float, int, bool]] = []

    def append(self, frame: Any, valid: bool, timestamp: int = 0) -> None:
        """Log one frame (anything with ``index`` and ``time_s``)."""
        self._rows.append((frame.index, frame.time_s, timestamp, bool(valid)))

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def valid(self) -> np.ndarray:
        """(T,) bool."""
        return np.array([r[3] for r in self._rows], bool)

    def arrays(self, timestamps: bool = False) -> dict[str, np.ndarray]:
        """``valid``, ``frame_index`` (T,) int64, ``time_s`` (T,) float64 and, asked, ``timestamp_us``."""
        out = {FrameKeys.VALID: self.valid,
               FrameKeys.FRAME_INDEX: np.array([r[0] for r in self._rows], np.int64),
               FrameKeys.TIME_S: np.array([r[1] for r in self._rows], np.float64)}
        if timestamps:
            out[FrameKeys.TIMESTAMP_US] = np.array([r[2] for r in self._rows], np.int64)
        return out


class OptionalRows:
    """Per-frame rows of a quantity that may be missing: nothing is spilled until its first row.

    Then NaN rows stand for the frames before it, and for every later frame
    without a row, so there is one row per frame; :attr:`spill` stays None
    when the quantity never came.
    """

    def __init__(self, folder: Path, dtype: np.dtype | str = np.float32):
        self.folder, self.dtype = folder, np.dtype(dtype)
        self.spill: SpillArray | None = None
        self._missing = 0

    def append(self, row: np.ndarray | None) -> None:
        if row is None:
            if self.spill is None:
                self._missing += 1
            else:
                self.spill.append(np.full(self.spill.shape, np.nan, self.dtype))
            return
        if self.spill is None:
            self.spill = SpillArray(self.folder, self.dtype)
            for _ in range(self._missing):
                self.spill.append(np.full(np.shape(row), np.nan, self.dtype))
        self.spill.append(row)

    def close(self) -> None:
        if self.spill is not None:
            self.spill.close()


def write_npz(path: Path, arrays: dict[str, np.ndarray],
              spilled: dict[str, tuple[SpillArray, np.ndarray | None]]) -> None:
    """A compressed ``.npz`` (as ``np.savez_compressed`` writes it) with some members streamed."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name, value in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value))
        for name, (spill, columns) in spilled.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                spill.write_npy(fh, columns)
