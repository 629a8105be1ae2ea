"""A fair share of the engine for every source: one bounded queue per source, drained
round-robin.

The event loop puts every received datagram (keyed by its source, e.g. (link, peer)) and
never blocks; the engine thread takes batches. A source that floods fills only its own
queue and loses only its own items (counted), so it cannot starve the others: each
non-empty source gets one item per round, whatever the others send.
"""

from __future__ import annotations

import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Hashable, Mapping
from typing import Generic, TypeVar

from dcl_gcs.errors import ConfigError

T = TypeVar("T")

# sources with a queue at once; a put from a new source beyond it is dropped (counted)
MAX_SOURCES = 65536
# drops of sources beyond max_sources distinct ones are counted under this key
OTHER_SOURCES = "(other sources)"


class FairQueue(Generic[T]):
    """Thread-safe per-source FIFO queues, each holding at most `per_source_cap` items.

    put() never blocks: an item beyond its source's cap (`per_source_cap` items, or with
    `cost` items worth `per_source_cost`: at least one item is always taken), or from a new
    source beyond `max_sources`, is dropped and counted in drops(); with `drop_oldest`, a
    full source's oldest items are dropped (counted) to make room instead, so that what
    is queued stays fresh. get_batch() takes up to max_items,
    round-robin over the sources in the order they became non-empty: one item per source per
    round, or with `cost` (deficit round-robin) items worth up to `quantum` per source per
    round, so that a source of large datagrams (70 frames each) gets no more decoding time
    than one of small ones."""

    def __init__(
        self,
        per_source_cap: int,
        max_sources: int = MAX_SOURCES,
        cost: Callable[[T], int] | None = None,
        quantum: int = 1,
        per_source_cost: int | None = None,
        drop_oldest: bool = False,
    ) -> None:
        if per_source_cap < 1:
            raise ConfigError(f"per_source_cap must be >= 1, got {per_source_cap}")
        if max_sources < 1:
            raise ConfigError(f"max_sources must be >= 1, got {max_sources}")
        if per_source_cost is not None and (cost is None or per_source_cost < 1):
            raise ConfigError("per_source_cost needs a cost function and must be >= 1")
        self.per_source_cap = per_source_cap
        self.per_source_cost = per_source_cost
        self.drop_oldest = drop_oldest
        self.max_sources = max_sources
        self._queues: dict[Hashable, deque[T]] = {}  # insertion order = round-robin order
        self._cost = cost
        self._quantum = max(1, quantum)
        self._credit: dict[Hashable, int] = {}  # deficit round-robin: what a source may take
        self._held: Counter[Hashable] = Counter()  # cost queued per source (with per_source_cost)
        self._drops: Counter[Hashable] = Counter()
        self._depth = 0
        self._depth_cost = 0
        self._ready = threading.Condition(threading.Lock())
        self._woken = False

    def put(self, source: Hashable, item: T) -> bool:
        """Queue `item` for `source`; False (and counted) if that source's queue is full
        (with drop_oldest, its oldest items make room instead, counted, and True)."""
        with self._ready:
            q = self._queues.get(source)
            if q is None:
                if len(self._queues) >= self.max_sources:
                    self._drop(source)
                    return False
                q = self._queues[source] = deque()
            c = 0 if self._cost is None else self._cost(item)
            cap = self.per_source_cost
            if self.drop_oldest:
                while q and (
                    len(q) >= self.per_source_cap
                    or (cap is not None and self._held[source] + c > cap)
                ):
                    self._drop_oldest(source, q)
            elif len(q) >= self.per_source_cap or (
                cap is not None and q and self._held[source] + c > cap
            ):
                self._drop(source)
                return False
            if cap is not None:
                self._held[source] += c
            self._depth_cost += c
            q.append(item)
            self._depth += 1
            self._ready.notify()
            return True

    def _drop_oldest(self, source: Hashable, q: deque[T]) -> None:
        old = q.popleft()
        c = 0 if self._cost is None else self._cost(old)
        self._depth -= 1
        self._depth_cost -= c
        if self.per_source_cost is not None:
            self._held[source] -= c
        self._drop(source)

    def _drop(self, source: Hashable) -> None:
        if source not in self._drops and len(self._drops) >= self.max_sources:
            source = OTHER_SOURCES  # the counter stays bounded too
        self._drops[source] += 1

    def get_batch(self, max_items: int, timeout_s: float) -> list[T]:
        """Up to `max_items`, round-robin across sources; waits up to `timeout_s` for the
        first item, and returns [] if none came."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        with self._ready:
            while self._depth == 0:
                if self._woken:
                    self._woken = False
                    return []
                left = deadline - time.monotonic()
                if left <= 0:
                    return []
                self._ready.wait(left)
            out: list[T] = []
            queues, cost, credit = self._queues, self._cost, self._credit
            held = self._held if self.per_source_cost is not None else None
            while len(out) < max_items and queues:
                for source in list(queues):
                    q = queues.pop(source)
                    if cost is None:
                        out.append(q.popleft())
                    else:
                        have = start = credit.pop(source, 0) + self._quantum
                        while q and len(out) < max_items and (c := cost(q[0])) <= have:
                            have -= c
                            out.append(q.popleft())
                        self._depth_cost -= start - have
                        if held is not None:
                            if q:
                                held[source] -= start - have
                            else:
                                held.pop(source, None)
                        if q:
                            credit[source] = have
                    if q:
                        queues[source] = q  # to the back of the round
                    if len(out) >= max_items:
                        break
            self._depth -= len(out)
            return out

    def wake(self) -> None:
        """Make a get_batch that is waiting return now (empty if nothing is queued)."""
        with self._ready:
            self._woken = True
            self._ready.notify_all()

    def drops(self) -> Mapping[Hashable, int]:
        """Items dropped so far, by source."""
        with self._ready:
            return dict(self._drops)

    @property
    def depth(self) -> int:
        """Items queued now, all sources together."""
        with self._ready:
            return self._depth

    @property
    def depth_cost(self) -> int:
        """The cost of the items queued now (bytes, for an inbox), all sources together
        (0 without a cost function)."""
        with self._ready:
            return self._depth_cost

    def __len__(self) -> int:
        return self.depth
