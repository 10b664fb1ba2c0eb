"""Feeding source packets to the scheduler: pulled on demand, or through a flow limiter.

A file source is pulled when the graph is ready (backpressure by
construction). A source with a :class:`~nodeflow.validate.FlowSpec` (and every
live source) runs in its own thread and hands packets over a bounded queue:
at most ``max_in_flight`` packets are queued or being processed; when full,
``block`` makes the producer wait, ``drop_oldest`` discards the oldest queued
packet and ``drop_newest`` the arriving one, so a slow graph behind a camera
keeps a bounded latency instead of an ever-growing backlog.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Iterator
from typing import Any

from nodeflow.errors import NodeFailed
from nodeflow.profile import NodeStats

Packet = tuple[int, dict[str, Any]]
_END = object()


class PulledFeed:
    """Packets taken from the source iterator when asked for (no thread)."""

    def __init__(self, node_id: str, node_type: str, packets: Iterator[Packet], stats: NodeStats):
        self.node_id, self.node_type = node_id, node_type
        self._it = packets
        self._stats = stats
        self.max_in_flight_seen = 1

    def next(self) -> Packet | None:
        """The next packet, or None at the end of the stream."""
        t0 = time.perf_counter_ns()
        try:
            item = next(self._it)
        except StopIteration:
            return None
        except Exception as exc:
            raise NodeFailed(self.node_id, self.node_type, None, exc) from exc
        self._stats.add(time.perf_counter_ns() - t0)
        return item

    def done(self) -> None:
        """The scheduler finished the packet it last took."""

    def stop(self) -> None:
        close = getattr(self._it, "close", None)
        if close is not None:
            close()


class LimitedFeed:
    """Packets produced in a thread into a bounded queue with a drop policy."""

    def __init__(self, node_id: str, node_type: str, packets: Iterator[Packet], stats: NodeStats,
                 max_in_flight: int, policy: str):
        self.node_id, self.node_type = node_id, node_type
        self._stats = stats
        self._max = max_in_flight
        self._policy = policy
        self._queue: deque = deque()
        self._processing = 0
        self._cond = threading.Condition()
        self._stopped = False
        self._error: BaseException | None = None
        self.max_in_flight_seen = 0
        self._thread = threading.Thread(target=self._produce, args=(packets,), daemon=True,
                                        name=f"nodeflow-source-{node_id}")
        self._thread.start()

    def _in_flight(self) -> int:
        return len(self._queue) + self._processing

    def _produce(self, packets: Iterator[Packet]) -> None:
        try:
            while True:
                t0 = time.perf_counter_ns()
                try:
                    item = next(packets)
                except StopIteration:
                    break
                self._stats.add(time.perf_counter_ns() - t0)
                with self._cond:
                    if self._stopped:
                        return
                    if self._in_flight() >= self._max:
                        if self._policy == "block":
                            while self._in_flight() >= self._max and not self._stopped:
                                self._cond.wait()
                        elif self._policy == "drop_oldest" and self._queue:
                            self._queue.popleft()
                            self._stats.dropped += 1
                        else:
                            self._stats.dropped += 1
                            continue
                    self._queue.append(item)
                    self.max_in_flight_seen = max(self.max_in_flight_seen, self._in_flight())
                    self._cond.notify_all()
        except Exception as exc:
            self._error = exc
        finally:
            with self._cond:
                self._queue.append(_END)
                self._cond.notify_all()

    def next(self) -> Packet | None:
        with self._cond:
            while not self._queue:
                self._cond.wait()
            item = self._queue.popleft()
            if item is _END:
                self._queue.appendleft(_END)
                if self._error is not None:
                    raise NodeFailed(self.node_id, self.node_type, None, self._error) from self._error
                return None
            self._processing = 1
            return item

    def done(self) -> None:
        with self._cond:
            self._processing = 0
            self._cond.notify_all()

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
