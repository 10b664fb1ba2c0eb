"""The output folder of a run: checked, locked, and never mixed with an earlier run.

:func:`claim` is called before a run writes anything into ``-o``:

* the path must be a folder that can be created and written (a file there, a
  file above it, or no write permission are usage errors, exit 2);
* a lock (``.nodeflow.lock``, held with ``flock`` for the whole run, so a
  killed run leaves no stale lock) makes a second concurrent run into the
  same folder refuse at once;
* a folder holding an earlier run (its ``manifest.json``) is refused unless
  ``replace`` is given; then the earlier run's files — the outputs its
  manifest lists, the manifest, the profile — are removed first;
* files an interrupted or killed run left behind (partial outputs, spill
  files) are removed.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from nodeflow.errors import EXIT_INVALID, NodeflowError

LOCK_FILE = ".nodeflow.lock"
MANIFEST = "manifest.json"
PARTIAL_PREFIX = ".partial."
SPILL_PREFIX = ".spill-"
RUN_FILES = (MANIFEST, "profile.json", "task.json")


class OutputFolderError(NodeflowError):
    """``-o`` cannot be used: not a folder, not writable, busy, or holding another run."""

    exit_code = EXIT_INVALID


@dataclass
class Claim:
    """A folder held for one run; :meth:`release` (or leaving the ``with``) frees it."""

    folder: Path
    _fd: int

    def release(self) -> None:
        if self._fd >= 0:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Claim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def check_folder(folder: Path) -> None:
    """Raise :class:`OutputFolderError` unless ``folder`` is, or can be made, a writable folder."""
    for parent in [folder, *folder.parents]:
        if parent.exists():
            if not parent.is_dir():
                where = "is a file" if parent == folder else f"is below the file {parent}"
                raise OutputFolderError(f"output folder {folder} {where}; give -o a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputFolderError(f"output folder {folder}: {parent} is not writable")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFolderError(f"output folder {folder} cannot be created: {exc.strerror}") from exc


def claim(folder: str | Path, replace: bool = False) -> Claim:
    """Check and lock ``folder`` for a run; see the module docstring.

    Parameters
    ----------
    folder : str or Path
    replace : bool
        Remove an earlier run's files instead of refusing (``--force``).

    Raises
    ------
    OutputFolderError
        With exit code 2.
    """
    folder = Path(folder)
    check_folder(folder)
    try:
        fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutputFolderError(f"output folder {folder}: cannot create its lock file: "
                                f"{exc.strerror}") from exc
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
        os.close(fd)
        raise OutputFolderError(f"output folder {folder} is in use by another run"
                                + (f" (process {holder})" if holder else "")
                                + "; wait for it or choose another -o") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    held = Claim(folder, fd)
    try:
        remove_leftovers(folder)
        if (folder / MANIFEST).exists():
            if not replace:
                raise OutputFolderError(
                    f"output folder {folder} holds an earlier run ({MANIFEST}); use --force to "
                    "replace it (its files are removed first) or choose another -o")
            remove_run(folder)
    except BaseException:
        held.release()
        raise
    return held


def remove_leftovers(folder: Path) -> list[Path]:
    """Remove partial outputs and spill files an interrupted or killed run left; return them."""
    found = [p for p in folder.rglob(f"{PARTIAL_PREFIX}*")] + list(folder.glob(f"{SPILL_PREFIX}*"))
    for path in found:
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    return found


def remove_run(folder: Path) -> list[Path]:
    """Remove the files of the run recorded in ``folder``'s manifest (and emptied sub-folders)."""
    try:
        outputs = json.loads((folder / MANIFEST).read_text()).get("outputs") or []
    except (OSError, ValueError, AttributeError):
        outputs = []
    root = folder.resolve()
    removed: list[Path] = []
    for name in [*outputs, *RUN_FILES]:
        path = (folder / name).resolve()
        if path.is_relative_to(root) and path != root and path.is_file():
            path.unlink()
            removed.append(path)
    for parent in sorted({p.parent for p in removed}, key=lambda p: len(p.parts), reverse=True):
        while parent != root and parent.is_relative_to(root):
            try:
                parent.rmdir()
            except OSError:
                break
            parent = parent.parent
    return removed
