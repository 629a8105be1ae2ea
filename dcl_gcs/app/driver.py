"""One driver for every source of events: live links, a recording, the synthetic swarm, a
CSV of ranges. A source is any iterable of `SessionEvent`s (a generator); `drive` feeds
them, in order, to one `Session`.

    result = drive(session, synthetic_events(swarm, duration_s=10), pace=RealTime(1.0))

Values that are not session events (a recorded estimate to compare with, say) go to
`observe`.
"""

from __future__ import annotations

import math
import threading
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
    """Pace ticks at `speed` times their recorded rate (the first tick is due at once).

    An operator steers it from another thread: `pause()`, `play()`, `set_speed()`, and
    `seek(t_ns)`: ticks before t_ns then pass at once (as fast as the engine runs), and the
    pace resumes at t_ns. `seek(t_ns, rewind=True)` lets ticks pass until the source
    restarted from its beginning (it calls `rewound()`), then runs fast to t_ns. While it
    waits, `idle()` runs every IDLE_S (so an operator's calls on the engine thread do not
    wait for the pace); `close()` ends every wait.
    """

    IDLE_S = 0.05

    def __init__(self, speed: float = 1.0, idle: Callable[[], None] | None = None) -> None:
        self.speed = _checked_speed(speed)
        self.idle = idle
        self.paused = False
        self.position_ns = -1  # the latest tick let through
        self.last_wait_s = 0.0
        self._origin: tuple[float, int] | None = None
        self._target_ns: int | None = None
        self._rewinding = False
        self._closed = False
        self._cond = threading.Condition()

    @property
    def seeking(self) -> bool:
        return self._target_ns is not None

    def pause(self) -> None:
        with self._cond:
            self.paused = True
            self._cond.notify_all()

    def play(self) -> None:
        self._change(paused=False)

    def set_speed(self, speed: float) -> None:
        self._change(speed=_checked_speed(speed))

    def seek(self, t_ns: int, rewind: bool = False) -> None:
        with self._cond:
            self._target_ns, self._rewinding, self._origin = t_ns, rewind, None
            self._cond.notify_all()

    def rewound(self) -> None:
        """The source restarted from its beginning: run fast to the seek's time."""
        with self._cond:
            self._rewinding = False
            self.position_ns = -1

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def _change(self, paused: bool | None = None, speed: float | None = None) -> None:
        with self._cond:
            if paused is not None:
                self.paused = paused
            if speed is not None:
                self.speed = speed
            self._origin = None  # the next tick is due at once, then paced from there
            self._cond.notify_all()

    def wait(self, t_ns: int) -> None:
        began = time.perf_counter()
        with self._cond:
            while not self._closed:
                target = self._target_ns
                if target is not None:
                    if self._rewinding or t_ns < target:
                        break
                    self._target_ns, self._origin = None, None
                if self.paused:
                    self._idle_wait(self.IDLE_S)
                    continue
                if self._origin is None:
                    self._origin = (time.perf_counter(), t_ns)
                wall0, t0 = self._origin
                delay = wall0 + (t_ns - t0) / 1e9 / self.speed - time.perf_counter()
                if delay <= 0:
                    break
                self._idle_wait(min(delay, self.IDLE_S))
            self.position_ns = t_ns
        self.last_wait_s = time.perf_counter() - began  # tick timings leave it out

    def _idle_wait(self, timeout_s: float) -> None:
        self._cond.wait(timeout_s)
        if self.idle is not None:
            self.idle()


def _checked_speed(speed: float) -> float:
    if not (speed > 0 and math.isfinite(speed)):
        raise ConfigError(f"replay speed must be positive, got {speed}")
    return float(speed)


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
    counts = result.counts
    first = last = -1
    on_data, tick = session.on_data, session.tick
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
    finally:
        result.wall_s = time.perf_counter() - t0
        result.first_t_ns, result.last_t_ns = first, last
    return result
