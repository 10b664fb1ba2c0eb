"""How many threads the native libraries use during a run.

A run limits the BLAS / OpenMP pools through threadpoolctl and every pool a
package registered here (a library with a thread pool of its own that
threadpoolctl does not see — the face package registers OpenCV's). Nodes work
on small arrays, where a second thread only adds wake-ups and contention.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from threadpoolctl import threadpool_limits


@dataclass(frozen=True)
class ThreadPool:
    """A library's thread count: how to read it and how to set it."""

    name: str
    get: Callable[[], int]
    set: Callable[[int], None]


POOLS: dict[str, ThreadPool] = {}


def register_thread_pool(name: str, get: Callable[[], int], set_: Callable[[int], None]) -> None:
    """Have every run's thread limit apply to this pool too (``get``/``set_`` its thread count)."""
    POOLS[name] = ThreadPool(name, get, set_)


@contextmanager
def limit_threads(threads: int | None) -> Iterator[None]:
    """At most ``threads`` threads in every pool inside the block, restored after; None changes nothing."""
    if threads is None:
        yield
        return
    before = {name: pool.get() for name, pool in POOLS.items()}
    try:
        for pool in POOLS.values():
            pool.set(threads)
        with threadpool_limits(limits=threads):
            yield
    finally:
        for name, count in before.items():
            POOLS[name].set(count)
