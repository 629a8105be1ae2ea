"""`replay --serve`: the replay drives its session on the engine thread, paced, while the
API and live page serve it: the same parts as a live service, a recording for links.

The operator steers it through `ReplayControl` (the API's `/api/v1/replay`): play, pause,
speed, and seek. A seek forward runs the events as fast as the engine goes up to the
requested time; a seek back restarts the replay from the recording's start control (a
fresh ingest, the engine restarted) and runs fast to the time. At the end it waits, so
the operator can seek back, as long as a page watches it; with no page open it ends there,
as a replay without pages does.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from api.views import ReplayCommand, ReplayStatus
from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.engine_thread import EngineThread, new_inbox
from dcl_gcs.app.live_links import LiveLinks
from dcl_gcs.app.replay import (
    ReplayOptions,
    ReplayResult,
    Verifier,
    ignore,
    replay_session,
)
from dcl_gcs.app.service import assemble
from dcl_gcs.app.session import Session
from dcl_gcs.engine import Localizer, engine_config_from_dict
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Tick
from dcl_gcs.pace import RealTime
from logs.reader import open_session
from logs.recorder import Recorder
from logs.replay_source import recorded_events, tick_span_ns


class ReplayControl:
    """The events of a served replay (iterate it on the engine thread) and their controls
    (call `status` / `command` from any thread). progress(1) is called per tick fed;
    watching() says whether a page is open (the replay then waits at its end).

    The source restarts from the recording's start when a seek goes back; it cannot while
    the replay is verified or written to a file (both need every event once, in order).
    """

    def __init__(
        self,
        src: Path,
        options: ReplayOptions,
        session: Session,
        first_events: Iterator[Any],
        pace: RealTime,
        can_rewind: bool,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        self.src, self.options, self.session = src, options, session
        self.pace = pace
        self.can_rewind = can_rewind
        self.start_ns, self.end_ns = tick_span_ns(src)
        self.finished = False
        self.stopped = threading.Event()  # EngineThread.stop sets it
        self._events = first_events
        self._rewind = threading.Event()
        self._lock = threading.Lock()
        self.progress = progress
        self.watching: Callable[[], bool] = lambda: False

    # -- any thread ---------------------------------------------------------------------
    def status(self) -> ReplayStatus:
        pace = self.pace
        at = max(pace.position_ns, self.start_ns) if pace.position_ns >= 0 else self.start_ns
        return ReplayStatus(
            playing=not pace.paused,
            speed=pace.speed,
            position_s=max(at - self.start_ns, 0) / 1e9,
            length_s=max(self.end_ns - self.start_ns, 0) / 1e9,
            seeking=pace.seeking or self._rewind.is_set(),
            finished=self.finished and not pace.seeking,
            method=self.session.view.config.method,
            source=self.src.name,
        )

    def command(self, cmd: ReplayCommand) -> ReplayStatus:
        """Play, pause, set the speed or seek; a ConfigError (a 400) for what cannot be."""
        with self._lock:
            if cmd.action == "pause":
                self.pace.pause()
            elif cmd.action == "play":
                self.pace.play()
            elif cmd.action == "speed":
                if cmd.speed is None:
                    raise ConfigError("a speed change needs `speed` (times real time)")
                self.pace.set_speed(cmd.speed)
            else:
                self._seek(cmd.position_s)
        return self.status()

    def _seek(self, position_s: float | None) -> None:
        if position_s is None:
            raise ConfigError("a seek needs `position_s` (s since the recording's first tick)")
        length_s = (self.end_ns - self.start_ns) / 1e9
        if not 0 <= position_s <= length_s + 1e-9:
            raise ConfigError(f"seek to {position_s} s: the recording lasts {length_s:.1f} s")
        target = self.start_ns + int(position_s * 1e9)
        back = self.pace.position_ns >= 0 and target < self.pace.position_ns
        if back and not self.can_rewind:
            raise ConfigError("cannot seek back while verifying or writing the re-run (-o)")
        if self.finished and not back:
            return  # nothing left ahead
        self.pace.seek(target, rewind=back)
        if back:
            self._rewind.set()

    # -- the engine thread --------------------------------------------------------------
    def __iter__(self) -> Iterator[Any]:
        while not self.stopped.is_set():
            for ev in self._events:
                yield ev
                if self.progress is not None and isinstance(ev, Tick):
                    self.progress(1)
                if self._rewind.is_set() or self.stopped.is_set():
                    break
            else:
                self.finished = True
                while self.watching() and not (self._rewind.is_set() or self.stopped.is_set()):
                    self._rewind.wait(RealTime.IDLE_S)
                    if self.pace.idle is not None:
                        self.pace.idle()
            if not self._rewind.is_set():
                return
            yield from self._restart()

    def _restart(self) -> Iterator[Any]:
        """The recording from its start control again."""
        start, self._events = recorded_events(open_session(self.src), self.options.overrides)
        # a fresh engine and ingest, as `replay_session` builds them: the re-run from the
        # start is the same as the first (tick numbers too)
        self.session.forget_unlanded()
        self.session.engine = Localizer(engine_config_from_dict(start.config))
        self.session.ingest = Ingest(IngestConfig(signing_key=self.options.signing_key))
        self.finished = False
        self._rewind.clear()
        self.pace.rewound()
        yield start


async def _replay(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    recorder = Recorder(options.out, {"replay": {"source": str(src)}}) if options.out else None
    log_ = open_session(src)
    session, events = replay_session(log_, options, recorder, views=True)
    result = ReplayResult(out=options.out, truncated=log_.truncated)
    verifier = Verifier(session, result) if options.verify else ignore
    pace = RealTime(options.speed or 1.0)
    rewind = not options.verify and recorder is None
    control = ReplayControl(src, options, session, events, pace, rewind, progress)
    ticker = EngineThread(session, control, pace=pace, observe=verifier)
    pace.idle = ticker.run_calls
    config = ServiceConfig(port=port, record=False)
    service = assemble(config, session, ticker, LiveLinks((), new_inbox()))
    service.replay = control
    control.watching = lambda: bool(service.hub.subscribers)
    stop = asyncio.Event()
    try:
        task = await service.start(stop)
        print(f"dcl-gcs replay: live page http://127.0.0.1:{service.http_port}/", flush=True)
        await task
    finally:
        if recorder is not None:
            recorder.close()
    result.ticks = session.counters.ticks
    result.frames = session.counters.frames
    result.method = session.engine.config.method
    if session.latest_score is not None:
        result.final_ale = session.latest_score.ale
    return result


def replay_serving(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    """Replay at options.speed (real time if max was asked) while serving on `port`, until
    the service is stopped (SIGINT/SIGTERM)."""
    return asyncio.run(_replay(src, options, port, progress))
