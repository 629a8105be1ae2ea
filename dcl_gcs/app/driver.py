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
from typing import Protocol

from dcl_gcs.app.session import Session
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Control, RangeReport, RawFrame, Tick, TruthSample, VehicleSeen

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


class Pace(Protocol):
    def wait(self, t_ns: int) -> None:
        """Return when the event stamped `t_ns` is due."""


class RealTime:
    """Pace ticks at `speed` times their recorded rate (the first tick is due at once)."""

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ConfigError(f"replay speed must be positive, got {speed}")
        self.speed = speed
        self._origin: tuple[float, int] | None = None

    def wait(self, t_ns: int) -> None:
        if self._origin is None:
            self._origin = (time.perf_counter(), t_ns)
        wall0, t0 = self._origin
        delay = wall0 + (t_ns - t0) / 1e9 / self.speed - time.perf_counter()
        if delay > 0:
            time.sleep(delay)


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
) -> DriveResult:
    """Feed `events` to `session` in order; ticks wait for `pace` when given."""
    result = DriveResult()
    t0 = time.perf_counter()
    try:
        for ev in events:
            result.counts[type(ev).__name__] += 1
            t = getattr(ev, "t_ns", -1)
            if t >= 0:
                if result.first_t_ns < 0:
                    result.first_t_ns = t
                result.last_t_ns = max(result.last_t_ns, t)
            if isinstance(ev, SESSION_EVENTS):
                if pace is not None and isinstance(ev, Tick):
                    pace.wait(ev.t_ns)
                dispatch(session, ev)
            elif observe is not None:
                observe(ev)
            else:
                raise ConfigError(f"not a session event: {type(ev).__name__}")
    finally:
        result.wall_s = time.perf_counter() - t0
    return result
