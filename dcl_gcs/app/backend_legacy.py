"""Transitional: today's `Service` seen as `ServiceParts`.

Until the composition root hands `ServiceBackend` its parts, it hands the Service itself;
`LegacyServiceParts` reads the Service's attributes. Delete this module with the Service's
split.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from api.views import RecordingStatus
from dcl_gcs.errors import ConfigError

if TYPE_CHECKING:
    from api.hub import Hub
    from dcl_gcs.app.config import ServiceConfig
    from dcl_gcs.app.session import Session
    from dcl_gcs.engine import EngineConfig


class _RecorderHealth(Protocol):
    @property
    def path(self) -> object: ...
    @property
    def ok(self) -> bool: ...
    @property
    def error(self) -> str | None: ...
    @property
    def messages(self) -> int: ...


class _Recorder(Protocol):
    @property
    def health(self) -> _RecorderHealth: ...


class LegacyService(Protocol):
    @property
    def session(self) -> Session: ...
    @property
    def config(self) -> ServiceConfig: ...
    @property
    def hub(self) -> Hub: ...
    @property
    def started_ns(self) -> int: ...
    @property
    def late_ticks(self) -> int: ...
    @property
    def tick_durations_s(self) -> list[float]: ...
    @property
    def links(self) -> Sequence[object]: ...
    @property
    def recorder(self) -> _Recorder | None: ...
    def start_recording(self) -> object: ...
    def stop_recording(self) -> _Recorder | None: ...


def _status(rec: _Recorder | None, active: bool) -> RecordingStatus:
    if rec is None:
        return RecordingStatus(active=False)
    h = rec.health
    return RecordingStatus(
        active=active, path=str(h.path), ok=h.ok, error=h.error, messages=h.messages
    )


class _LegacyRecording:
    def __init__(self, service: LegacyService) -> None:
        self.s = service

    def status(self) -> RecordingStatus:
        return _status(self.s.recorder, True)

    def start(self) -> RecordingStatus:
        self.s.start_recording()
        return self.status()

    def stop(self) -> RecordingStatus:
        rec = self.s.stop_recording()
        return _status(rec, False)


class _LegacyLinks:
    def __init__(self, service: LegacyService) -> None:
        self.s = service

    @property
    def urls(self) -> tuple[str, ...]:
        return tuple(self.s.config.links)

    @property
    def open_count(self) -> int:
        return len(self.s.links)


class _LegacyTicker:
    def __init__(self, service: LegacyService) -> None:
        self.s = service
        self.overrun_ticks = 0
        self.skipped_ticks = 0

    @property
    def late_ticks(self) -> int:
        return self.s.late_ticks

    def durations_s(self) -> list[float]:
        return list(self.s.tick_durations_s)


class LegacyServiceParts:
    """ServiceParts over today's Service (control runs at once, on the caller's thread)."""

    def __init__(self, service: LegacyService) -> None:
        self.s = service
        self.recording = _LegacyRecording(service)
        self.links = _LegacyLinks(service)
        self.ticker = _LegacyTicker(service)

    @property
    def session(self) -> Session:
        return self.s.session

    @property
    def hub(self) -> Hub:
        return self.s.hub

    @property
    def config(self) -> ServiceConfig:
        return self.s.config

    @property
    def started_ns(self) -> int:
        return self.s.started_ns

    def submit(
        self, action: str, config: EngineConfig | None, iterations_per_tick: int | None
    ) -> None:
        now = time.time_ns()
        if action == "reset":
            self.s.session.reset(now)
        elif action == "reconfigure" and config is not None:
            self.s.session.reconfigure(now, config, iterations_per_tick)
        else:
            raise ConfigError(f"unknown control action {action!r}")
