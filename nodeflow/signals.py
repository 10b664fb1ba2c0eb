"""Ctrl-C and SIGTERM during a run: stop once, then let the outputs be finished.

While :func:`handling_signals` is active (``nodeflow run``, ``batch``,
``ablate`` install it in the main thread), SIGINT and SIGTERM both raise
:class:`Interrupted` — a ``KeyboardInterrupt`` naming the signal — the first
time. From then on, and whenever code runs inside :func:`finalising`
(closing nodes, renaming outputs, writing the manifest), a further signal is
only noted, so a second Ctrl-C cannot leave a run without its manifest or
with half-written files.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

EXIT_BY_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (``signum``: SIGINT or SIGTERM)."""

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        return EXIT_BY_SIGNAL.get(self.signum, 130)


class _State:
    def __init__(self) -> None:
        self.active = False
        self.received: int | None = None
        self.depth = 0


_STATE = _State()


def _handler(signum: int, frame: FrameType | None) -> None:
    if _STATE.received is not None or _STATE.depth:
        _STATE.received = _STATE.received or signum
        print(f"{signal.Signals(signum).name}: finishing the outputs and the manifest first",
              file=sys.stderr)
        return
    _STATE.received = signum
    raise Interrupted(signum)


@contextmanager
def handling_signals() -> Iterator[None]:
    """SIGINT and SIGTERM as :class:`Interrupted` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread() or _STATE.active:
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _STATE.active, _STATE.received, _STATE.depth = True, None, 0
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _STATE.active = False


@contextmanager
def finalising() -> Iterator[None]:
    """Signals arriving inside are noted, not raised (outputs being finished)."""
    _STATE.depth += 1
    try:
        yield
    finally:
        _STATE.depth -= 1


def stop_requested() -> int | None:
    """The signal that asked the run to stop, if one did (for loops over many runs)."""
    return _STATE.received
