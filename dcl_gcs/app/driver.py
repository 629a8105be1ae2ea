"""One driver for every source of events: live links, a recording, the synthetic swarm, a
CSV of ranges. A source is any iterable of `SessionEvent`s (a generator); `drive` feeds
them, in order, to one `Session`.

    result = drive(session, synthetic_events(swarm, duration_s=10), pace=RealTime(1.0))

Values that are not session events (a recorded estimate to compare with, say) go to
`observe`.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from dcl_gcs.app.session import Session
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Control, RangeReport, RawFrame, Tick, TruthSample, VehicleSeen
from dcl_gcs.pace import Pace

SESSION_EVENTS = (RawFrame, Tick, Control, RangeReport, VehicleSeen, TruthSample)


def dispatch(session: Session, ev: object) -> None:
    """Hand one event to the session."""
    if isinstance(ev, RawFrame):
        session.on_data(ev.data, ev.t_ns, ev.link, ev.peer)
    elif isinstance(ev, Tick):
        session.tick(ev.t_ns, ev.iterations, ev.budget_s)
    elif isinstance(ev, Control):
        session.control(ev)
    elif isinstance(ev, RangeReport | VehicleSeen | TruthSample):
        session.on_event(ev)
    else:
        raise ConfigError(f"not a session event: {type(ev).__name__}")


MAX_BATCH = 4096  # raw frames decoded together at most (a tick's worth, usually)


def _batches(session: Session) -> bool:
    """Whether the session's ingest decodes runs of datagrams together."""
    return session.ingest is not None and hasattr(session.ingest, "feed_batch")


@dataclass
class DriveResult:
    """What a drive fed: events by type name, the time they spanned, the wall time taken."""

    counts: Counter[str] = field(default_factory=Counter)
    first_t_ns: int = -1
    last_t_ns: int = -1
    wall_s: float = 0.0

    @property
    def span_s(self) -> float:
        return max(self.last_t_ns - self.first_t_ns, 0) / 1e9


def drive(
    session: Session,
    events: Iterable[object],
    pace: Pace | None = None,
    observe: Callable[[object], None] | None = None,
    batch_frames: bool = False,
) -> DriveResult:
    """Feed `events` to `session` in order; ticks wait for `pace` when given.
    batch_frames: each run of raw frames (up to the next other event) is decoded together
    (`Session.on_datagrams`, array passes): for a source that is read ahead, a recording or
    the synthetic swarm, not for one whose events interleave with calls (the engine
    thread's), which would then see the frames before them not yet fed."""
    result = DriveResult()
    counts = result.counts
    first = last = -1
    on_data, tick = session.on_data, session.tick
    # a run of raw frames is decoded together (array passes) when the ingest can
    batch: list[RawFrame] | None = [] if batch_frames and _batches(session) else None
    t0 = time.perf_counter()
    try:
        for ev in events:  # `dispatch`, with the bulk of every source (frames, ticks) inlined
            counts[ev.__class__.__name__] += 1
            t = getattr(ev, "t_ns", -1)
            if t >= 0:
                if first < 0:
                    first = t
                if t > last:
                    last = t
            if ev.__class__ is RawFrame and batch is not None:
                batch.append(ev)
                if len(batch) >= MAX_BATCH:
                    session.on_datagrams(batch)
                    batch = []
                continue
            if batch:
                session.on_datagrams(batch)
                batch = []
            if isinstance(ev, RawFrame):
                on_data(ev.data, ev.t_ns, ev.link, ev.peer)
            elif isinstance(ev, Tick):
                if pace is not None:
                    pace.wait(ev.t_ns)
                tick(ev.t_ns, ev.iterations, ev.budget_s)
            elif isinstance(ev, SESSION_EVENTS):
                dispatch(session, ev)
            elif observe is not None:
                observe(ev)
            else:
                raise ConfigError(f"not a session event: {type(ev).__name__}")
        if batch:
            session.on_datagrams(batch)
    finally:
        result.wall_s = time.perf_counter() - t0
        result.first_t_ns, result.last_t_ns = first, last
    return result
