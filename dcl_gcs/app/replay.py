"""Replay: a recorded session driven, in recorded order, through the same bridge decoding
and the same engine as live (`driver.drive`), optionally compared bit for bit with what
was recorded.

    result = replay_file(path, ReplayOptions(verify=True))
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session, session_for
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Control, Tick
from dcl_gcs.pace import RealTime
from logs.reader import SessionLog, open_session
from logs.recorder import Recorder
from logs.replay_source import RecordedEstimate, recorded_events

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReplayOptions:
    """overrides: engine settings to change (method, alpha, beta, ...): a re-run, not a
    verification. speed: 1.0 real time, 10.0 ten times faster, None as fast as possible."""

    verify: bool = False
    overrides: dict[str, Any] = field(default_factory=dict)
    speed: float | None = None
    signing_key: bytes | None = None
    out: Path | None = None

    def __post_init__(self) -> None:
        if self.verify and self.overrides:
            raise ConfigError(
                "--verify compares with the recording: it cannot be combined with other parameters"
            )


@dataclass
class ReplayResult:
    ticks: int = 0
    frames: int = 0
    compared: int = 0
    mismatches: int = 0
    first_mismatch: str | None = None
    truncated: bool = False
    method: str = ""
    final_ale: float | None = None
    wall_s: float = 0.0
    recorded_s: float = 0.0
    out: Path | None = None

    @property
    def speedup(self) -> float:
        return self.recorded_s / self.wall_s if self.wall_s > 0 else float("inf")


class Verifier:
    """Compares each recorded estimate with the replayed session's latest (an observer)."""

    def __init__(self, session: Session, result: ReplayResult) -> None:
        self.session, self.result = session, result

    def __call__(self, ev: object) -> None:
        if not isinstance(ev, RecordedEstimate):
            return
        r = self.result
        r.compared += 1
        latest = self.session.latest
        diff = ["missing"] if latest is None or latest.tick != ev.tick else ev.differences(latest)
        if diff:
            r.mismatches += 1
            if r.first_mismatch is None:
                r.first_mismatch = f"tick {ev.tick} (t_ns {ev.t_ns}): {', '.join(diff)} differ"


def replay_session(
    log_: SessionLog, options: ReplayOptions, recorder: Recorder | None = None, views: bool = False
) -> tuple[Session, Iterator[Any]]:
    """A session started as the recording's was, and the events that follow its start
    (views: keep the session's view fresh, for an API that serves it)."""
    start, rest = recorded_events(log_, options.overrides)
    ingest = Ingest(IngestConfig(signing_key=options.signing_key))
    session = session_for(
        start.config, ingest=ingest, recorder=recorder, chunk_iterations=None, views=views
    )
    session.control(Control(start.t_ns, "start", start.config))
    return session, rest


def ignore(ev: object) -> None:
    """An observer for re-runs: recorded estimates are not compared."""


def counted(events: Iterable[Any], progress: Callable[[int], None] | None) -> Iterable[Any]:
    """`events`, calling progress(1) after each Tick (`events` itself without progress)."""
    return events if progress is None else _counted(events, progress)


def _counted(events: Iterable[Any], progress: Callable[[int], None]) -> Iterator[Any]:
    for ev in events:
        yield ev
        if isinstance(ev, Tick):
            progress(1)


def replay_file(
    path: str | Path,
    options: ReplayOptions,
    progress: Callable[[int], None] | None = None,
    on_session: Callable[[Session], None] | None = None,
) -> ReplayResult:
    """Replay `path`; with options.out, write the re-run to a new MCAP file."""
    recorder = None
    if options.out is not None:
        meta = {"replay": {"source": str(path), "overrides": options.overrides}}
        recorder = Recorder(options.out, meta)
    log_ = open_session(path)
    result = ReplayResult(out=options.out, truncated=False)
    try:
        session, events = replay_session(log_, options, recorder)
        if on_session is not None:
            on_session(session)
        pace = RealTime(options.speed) if options.speed is not None else None
        observe = Verifier(session, result) if options.verify else ignore
        drove = drive(session, counted(events, progress), pace, observe, batch_frames=True)
    finally:
        if recorder is not None:
            recorder.close()
    result.ticks = drove.counts["Tick"]
    result.frames = drove.counts["RawFrame"]
    result.method = session.engine.config.method
    result.wall_s = drove.wall_s
    result.recorded_s = drove.span_s
    result.truncated = log_.truncated
    if session.latest_score is not None:
        result.final_ale = session.latest_score.ale
    return result
