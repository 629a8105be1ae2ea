"""The engine's own thread: the live session is driven here, never on the event loop.

The event loop (links, HTTP, WebSocket, signals) only puts received bytes into the inbox
and asks for work with `call`; the engine thread decodes, ticks, records and publishes.
A tick that runs long can therefore not stall I/O: it is cut short between solver chunks
at its budget, and ticks whose time has passed are skipped, both counted.

    clock = LiveClock(new_inbox(), tick_hz=10.0)
    ticker = EngineThread(session, clock)
    ticker.start()
    clock.inbox.put((link, peer), RawFrame(...))  # from the event loop: never blocks
    ticker.call(lambda: session.control(...))     # runs between events; returns a Future
    ticker.stop(timeout_s=2.0)
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future
from typing import Any, TypeVar

from bridges.fair_queue import FairQueue
from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.events import RawFrame, Tick
from dcl_gcs.pace import RealTime

T = TypeVar("T")

log = logging.getLogger(__name__)

BATCH = 32  # datagrams handled between two looks at the clock (a few ms of decoding)
DURATIONS_KEPT = 1000
# A tick that starts more than this share of its period after its time counts as late.
# Less is jitter: the engine thread shares the GIL with the event loop and the recorder's
# encoder, and waking from a wait and taking the GIL back alone can cost a few ms.
LATE_FRACTION = 0.25


Inbox = FairQueue[RawFrame]  # per (link, peer): a flooding sender fills only its own queue
# Bounded by bytes, not datagrams: a gateway's datagram carries many ranges, and losing one
# loses them all. 1 MiB a sender: at the 80k ranges/s of 10,000 robots through 4 gateways
# (about 0.45 MB/s a gateway) that is 2 s, 20 tick periods at 10 Hz, so a tick or a stall
# of a second drops nothing. A sender the engine cannot keep up with loses its OLDEST
# datagrams (counted as inbox_full): a queue longer than the edges' lifetime (5 s) would
# only hand the engine ranges that are stale on arrival.
INBOX_SOURCE_BYTES = 1 << 20
INBOX_PER_SOURCE = 4096  # datagrams a sender may have queued, however small
INBOX_QUANTUM_BYTES = 1500  # each sender may have about one full datagram decoded per round
# When a tick runs past the next one's time, the inbox gets as long as that tick took (at
# least INGEST_SHARE of a period, at most until it is empty) before the next tick: ranges
# keep landing (ticks are then late and skipped, counted) instead of waiting behind ticks.
INGEST_SHARE = 0.3


def datagram_bytes(frame: RawFrame) -> int:
    return len(frame.data)


def new_inbox() -> Inbox:
    """Fair by bytes, not datagrams: decoding costs by the frame, and a datagram may hold
    one frame or seventy."""
    return FairQueue(
        INBOX_PER_SOURCE,
        cost=datagram_bytes,
        quantum=INBOX_QUANTUM_BYTES,
        per_source_cost=INBOX_SOURCE_BYTES,
        drop_oldest=True,
    )


class LiveClock:
    """The live source: received datagrams from the inbox, and a Tick every period of the
    wall clock. A tick that starts over LATE_FRACTION of a period after its time is late;
    periods that passed entirely are skipped (both counted). After a tick that ended past
    the next one's time, the inbox has as long as that tick took (at least INGEST_SHARE of
    a period; less if it empties) before the next tick: ticks that cannot keep up do not
    starve the ranges."""

    def __init__(self, inbox: Inbox, tick_hz: float, budget_fraction: float = 0.6) -> None:
        self.inbox = inbox
        self.period_s = 1.0 / tick_hz
        self.budget_s = budget_fraction * self.period_s
        self.late_ticks = 0
        self.skipped_ticks = 0
        self.stopped = threading.Event()

    def __iter__(self) -> Iterator[Any]:
        clock = time.monotonic
        due = clock() + self.period_s
        owed = 0.0  # after a tick that ran into the next period: the inbox's turn until then
        while not self.stopped.is_set():
            now = clock()
            if now < due:
                yield from self.inbox.get_batch(BATCH, due - now)
                continue
            if now < owed:
                got = self.inbox.get_batch(BATCH, 0.0)
                if got:
                    yield from got
                    continue
            behind = now - due
            if behind >= self.period_s:
                missed = int(behind // self.period_s)
                self.skipped_ticks += missed
                due += missed * self.period_s
            if behind > LATE_FRACTION * self.period_s:
                self.late_ticks += 1
            due += self.period_s
            started = clock()
            yield Tick(time.time_ns(), budget_s=self.budget_s)
            done = clock()
            turn = max(INGEST_SHARE * self.period_s, done - started)
            owed = done + turn if done >= due else 0.0


class EngineThread:
    """Drives `session` from `source` on its own thread, running `call`ed work between
    events, and timing every tick.

    source: any iterable of session events (a LiveClock, whose counts it reports and which
    it stops, or a recording); pace (a recording's) and observe: as `drive`.
    """

    def __init__(
        self,
        session: Session,
        source: Iterable[Any],
        pace: RealTime | None = None,
        observe: Callable[[object], None] | None = None,
    ) -> None:
        self.session = session
        self.source = source
        self.clock = source if isinstance(source, LiveClock) else None  # live: the tick clock
        self.pace = pace
        self.observe = observe
        self._calls: deque[tuple[Callable[[], Any], Future[Any]]] = deque()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._durations: deque[float] = deque(maxlen=DURATIONS_KEPT)
        self.error: BaseException | None = None
        self.done = threading.Event()

    # -- from any thread ----------------------------------------------------------------
    @property
    def late_ticks(self) -> int:
        return 0 if self.clock is None else self.clock.late_ticks

    @property
    def skipped_ticks(self) -> int:
        return 0 if self.clock is None else self.clock.skipped_ticks

    @property
    def overrun_ticks(self) -> int:
        """Ticks cut short by their time budget."""
        return self.session.counters.cut_ticks

    def durations_s(self) -> list[float]:
        return list(self._durations)

    def call(self, fn: Callable[[], T]) -> Future[T]:
        """Run fn on the engine thread between two events; its result or error in the Future
        (run at once on this thread when the engine thread is not running)."""
        fut: Future[T] = Future()
        if self._thread is None or self.done.is_set():
            _run_call(fn, fut)
            return fut
        self._calls.append((fn, fut))
        self._wake()
        return fut

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="dcl-engine", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> bool:
        """Stop after the current event; True if the thread ended within timeout_s."""
        self._stop.set()
        if self.pace is not None:
            self.pace.close()  # a paused replay's pace waits for this
        if self.clock is not None:
            self.clock.stopped.set()
        self._wake()
        if self._thread is None:
            return True
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            log.warning("engine thread still busy after %.1f s; leaving it", timeout_s)
            return False
        return True

    def _wake(self) -> None:
        if self.clock is not None:
            self.clock.inbox.wake()

    # -- on the engine thread -----------------------------------------------------------
    def run_calls(self) -> None:
        """Run the queued calls now (a pace or source that waits long calls this)."""
        while self._calls:
            _run_call(*self._calls.popleft())

    def _events(self) -> Iterator[Any]:
        clock = time.perf_counter
        for ev in self.source:
            self.run_calls()
            if self._stop.is_set():
                return
            if not isinstance(ev, Tick):
                yield ev
                continue
            t0 = clock()
            yield ev
            waited = 0.0 if self.pace is None else self.pace.last_wait_s  # pacing is no work
            self._durations.append(max(clock() - t0 - waited, 0.0))

    def _run(self) -> None:
        try:
            drive(self.session, self._events(), self.pace, self.observe)
        except BaseException as exc:
            self.error = exc
            log.exception("the engine thread stopped on an error")
        finally:
            self.done.set()
            while self._calls:
                _run_call(*self._calls.popleft())


def _run_call(fn: Callable[[], T], fut: Future[T]) -> None:
    try:
        fut.set_result(fn())
    except BaseException as exc:  # the caller gets it
        fut.set_exception(exc)
