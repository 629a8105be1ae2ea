"""Replay: a recorded session fed, in recorded order, through the same bridge decoding and
the same engine as live (`Session`), optionally compared bit for bit with what was recorded.

    result = replay_file(path, ReplayOptions(verify=True))
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.session import Session, engine_config_from_dict
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from logs import schemas
from logs.reader import open_session
from logs.recorder import Recorder
from logs.replay_source import Control, RawFrame, RecordedEstimate, Tick, iter_session_events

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


class Replayer:
    """Drives a Session from recorded events; `step(event)` handles one."""

    def __init__(self, options: ReplayOptions, recorder: Recorder | None = None) -> None:
        self.options = options
        self.recorder = recorder
        self.session: Session | None = None
        self.result = ReplayResult()
        self._first_t = -1
        self._last_t = -1
        self.on_session: Callable[[Session], None] | None = None

    def _config(self, recorded: dict[str, Any]) -> EngineConfig:
        """The recorded engine config with this replay's overrides."""
        cfg = engine_config_from_dict(
            {k: v for k, v in recorded.items() if k != "iterations_per_tick"}
        )
        return cfg.changed(self.options.overrides)

    def _start(self, config: dict[str, Any]) -> Session:
        cfg = self._config(config)
        ipt = int(
            self.options.overrides.get("iterations_per_tick", config.get("iterations_per_tick", 20))
        )
        ingest = Ingest(IngestConfig(signing_key=self.options.signing_key))
        session = Session(Localizer(cfg), ingest, self.recorder, ipt)
        if self.recorder is not None:
            self.recorder.control(
                self._last_t if self._last_t >= 0 else 0, "start", session.control_config(cfg)
            )
        self.result.method = cfg.method
        if self.on_session is not None:
            self.on_session(session)
        return session

    def step(self, ev: Any) -> None:
        t = getattr(ev, "t_ns", -1)
        if t >= 0:
            if self._first_t < 0:
                self._first_t = t
            self._last_t = max(self._last_t, t)
        if isinstance(ev, Control):
            if ev.action == "start" or self.session is None:
                self.session = self._start(ev.config)
            elif ev.action == "reset":
                self.session.reset(ev.t_ns)
            elif ev.action == "reconfigure":
                cfg = self._config(ev.config)
                ipt = ev.config.get("iterations_per_tick")
                self.session.reconfigure(
                    ev.t_ns, cfg, None if "iterations_per_tick" in self.options.overrides else ipt
                )
            return
        if self.session is None:
            raise ConfigError(
                "the recording has no start record (control 'start'): it cannot be replayed"
            )
        if isinstance(ev, RawFrame):
            self.session.on_data(ev.data, ev.t_ns, ev.link)
            self.result.frames += 1
        elif isinstance(ev, Tick):
            self.session.tick(
                ev.t_ns, None if "iterations_per_tick" in self.options.overrides else ev.iterations
            )
            self.result.ticks += 1
        elif isinstance(ev, RecordedEstimate) and self.options.verify:
            self._compare(ev)

    def _compare(self, rec: RecordedEstimate) -> None:
        assert self.session is not None
        self.result.compared += 1
        latest = self.session.latest
        diff = ["missing"] if latest is None or latest.tick != rec.tick else rec.differences(latest)
        if diff:
            self.result.mismatches += 1
            if self.result.first_mismatch is None:
                self.result.first_mismatch = (
                    f"tick {rec.tick} (t_ns {rec.t_ns}): {', '.join(diff)} differ"
                )

    def finish(self) -> ReplayResult:
        r = self.result
        r.recorded_s = max(self._last_t - self._first_t, 0) / 1e9
        if self.session is not None and self.session.latest_score is not None:
            r.final_ale = self.session.latest_score.ale
        return r


def replay_file(
    path: str | Path,
    options: ReplayOptions,
    progress: Callable[[int], None] | None = None,
    on_session: Callable[[Session], None] | None = None,
) -> ReplayResult:
    """Replay `path`; with options.out, write the re-run to a new MCAP file."""
    if options.verify and options.overrides:
        raise ConfigError(
            "--verify compares with the recording: it cannot be combined with other parameters"
        )
    recorder = None
    if options.out is not None:
        meta = {"replay": {"source": str(path), "overrides": str(options.overrides)}}
        recorder = Recorder(options.out, meta)
    replayer = Replayer(options, recorder)
    replayer.on_session = on_session
    log_ = open_session(path)
    t0 = time.perf_counter()
    pace_origin: tuple[float, int] | None = None
    try:
        for ev in iter_session_events(log_):
            if options.speed is not None and isinstance(ev, Tick):
                if pace_origin is None:
                    pace_origin = (time.perf_counter(), ev.t_ns)
                due = pace_origin[0] + (ev.t_ns - pace_origin[1]) / 1e9 / options.speed
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            replayer.step(ev)
            if progress is not None and isinstance(ev, Tick):
                progress(1)
    finally:
        if recorder is not None:
            recorder.close()
    result = replayer.finish()
    result.wall_s = time.perf_counter() - t0
    result.truncated = log_.truncated
    result.out = options.out
    return result


def tick_count(path: str | Path) -> int | None:
    """Ticks in a finished recording (from its summary), None if unknown."""
    counts = open_session(path).summary_counts
    return counts.get(schemas.TICKS)
