"""The pace of a timed source: when an event stamped `t_ns` is due on the wall clock.

`drive(session, events, pace)` (`dcl_gcs.app.driver`) waits for the pace before each tick;
without one, a source runs as fast as the engine goes.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Protocol

from dcl_gcs.errors import ConfigError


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
