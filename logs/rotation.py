"""Recording in parts under a disk budget: a `Recorder` that rotates by size and duration.

`RotatingRecorder` has the Recorder's methods. It starts a new part file (a finished,
stand-alone MCAP) when the open part reaches `max_mb` or spans `max_s` of session time,
writes at the head of each new part a `control` "start" with the engine config last
recorded (so each part replays on its own, as a new session), and keeps the
`session-*.mcap` files of its directory under `budget_mb`:

- when_full="delete-oldest": the oldest finished recordings are deleted (never the open
  part, never a file that is not a `session-*.mcap`);
- when_full="stop": recording stops; `status` says so (ok False, with the reason).

Limits are checked at every `tick` (the service ticks at 10 Hz), against the bytes flushed
to the OS (the recorder flushes every second), so a part may exceed `max_mb` by about a
second of traffic. A part's span is session time (the ticks' `t_ns`) since its first
tick, so a replayed session rotates as the live one did. Call from one thread, as the Recorder; a message racing a rotation lands
in the old or the new part, never nowhere.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, Literal

from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeColumns, RangeReport, TruthSample, VehicleSeen
from dcl_gcs.frame import SwarmFrame
from logs.recorder import Recorder, RecorderHealth, session_path

log = logging.getLogger(__name__)

WhenFull = Literal["delete-oldest", "stop"]
_MB = 1_000_000
PATTERN = "session-*.mcap"


@dataclass(frozen=True)
class RecordingPolicy:
    """max_mb: a part's size; max_s: a part's span of session time; budget_mb: the total of
    the directory's recordings; when_full: what happens at the budget. Defaults: 512 MB or
    an hour per part, 10 GB in all, oldest deleted first."""

    max_mb: float = 512.0
    max_s: float = 3600.0
    budget_mb: float = 10_000.0
    when_full: WhenFull = "delete-oldest"

    def __post_init__(self) -> None:
        for name in ("max_mb", "max_s", "budget_mb"):
            value = getattr(self, name)
            if not value > 0:
                raise ConfigError(f"recording policy: {name} must be > 0, got {value}")
        if self.max_mb > self.budget_mb:
            raise ConfigError(
                f"recording policy: a part (max_mb={self.max_mb:g}) must fit in the budget "
                f"(budget_mb={self.budget_mb:g})"
            )
        if self.when_full not in ("delete-oldest", "stop"):
            raise ConfigError(
                f"recording policy: when_full must be 'delete-oldest' or 'stop', "
                f"got {self.when_full!r}"
            )

    @property
    def max_bytes(self) -> int:
        return int(self.max_mb * _MB)

    @property
    def budget_bytes(self) -> int:
        return int(self.budget_mb * _MB)


@dataclass(frozen=True)
class RecordingStatus:
    """active: a part is open; path: the open (or last) part; ok: no write failure and not
    stopped; error: why not ok; messages/bytes: over every part of this recording; parts:
    files started; deleted: old recordings removed for the budget; dir_bytes: the
    directory's recordings now; budget_bytes and policy: the limits."""

    active: bool
    path: Path | None
    ok: bool
    error: str | None
    messages: int
    bytes: int
    parts: int
    deleted: int
    dir_bytes: int
    budget_bytes: int
    policy: RecordingPolicy


def recordings_bytes(directory: Path) -> int:
    """Total size of the `session-*.mcap` files in `directory`."""
    total = 0
    for p in Path(directory).glob(PATTERN):
        try:
            total += p.stat().st_size
        except OSError:
            continue  # removed meanwhile
    return total


class RotatingRecorder:
    """Records a session into parts in `directory` under `policy` (see the module doc).

    metadata: as Recorder's; each part adds a "part" record (index, first part's name).
    now: the wall clock naming the files (tests pass their own).
    """

    raw_frame: Callable[[int, str, bytes], None]
    event: Callable[[RangeReport | RangeColumns | VehicleSeen | TruthSample], None]
    estimate: Callable[..., None]  # (est, std_m=None)
    stats: Callable[[int, dict[str, Any]], None]

    def __init__(
        self,
        directory: Path,
        metadata: Mapping[str, Mapping[str, Any]],
        policy: RecordingPolicy | None = None,
        flush_interval_s: float = 1.0,
        now: Callable[[], datetime] = lambda: datetime.now(UTC),
        frame: SwarmFrame | None = None,
    ) -> None:
        self._dir = Path(directory)
        self._frame = frame  # one for every part: /tf continues across them
        self._meta = {k: dict(v) for k, v in metadata.items()}
        self.policy = policy or RecordingPolicy()
        self._flush_s = flush_interval_s
        self._now = now
        self._rec: Recorder | None = None
        self._first: str = ""
        self._parts = 0
        self._deleted = 0
        self._done_messages = 0
        self._done_failures = 0
        self._done_bytes = 0
        self._finished_bytes = 0  # the directory's recordings but the open part
        self._part_t0_ns: int | None = None
        self._config: dict[str, Any] | None = None
        self._stopped: str | None = None
        self._dropped = 0
        self._last: Path | None = None
        self._closed = False
        self._open_part(None)

    # -- parts ------------------------------------------------------------------------------
    def _open_part(self, t_ns: int | None) -> None:
        now = self._now()
        path = session_path(self._dir, now)
        while self._last is not None and path.name <= self._last.name:  # names keep order
            now += timedelta(microseconds=1)
            path = session_path(self._dir, now)
        self._parts += 1
        self._first = self._first or path.name
        meta = {**self._meta, "part": {"index": self._parts, "first": self._first}}
        rec = Recorder(path, meta, self._flush_s, self._frame)
        if self._config is not None and t_ns is not None:
            rec.control(t_ns, "start", self._config)
        self._rec, self._last = rec, path
        self._part_t0_ns = t_ns
        self.raw_frame, self.event = rec.raw_frame, rec.event
        self.estimate, self.stats = rec.estimate, rec.stats
        self._finished_bytes = max(0, recordings_bytes(self._dir) - rec.health.bytes_written)
        log.info("recording part %d to %s", self._parts, path)

    def _close_part(self) -> None:
        rec = self._rec
        if rec is None:
            return
        rec.close()
        h = rec.health
        self._done_messages += h.messages
        self._done_failures += h.write_failures
        self._done_bytes += h.bytes_written
        self._rec = None

    def _check(self, t_ns: int) -> None:
        rec = self._rec
        if rec is None:
            return
        if self._part_t0_ns is None:
            self._part_t0_ns = t_ns
        part_bytes = rec.health.bytes_written
        if self._finished_bytes + part_bytes > self.policy.budget_bytes and not self._make_room(
            part_bytes
        ):
            return
        p = self.policy
        if part_bytes >= p.max_bytes or t_ns - self._part_t0_ns >= p.max_s * 1e9:
            self._close_part()
            self._open_part(t_ns)
            self._make_room(self._rec.health.bytes_written if self._rec else 0)

    def _make_room(self, open_bytes: int) -> bool:
        """Bring the directory under the budget; False if recording had to stop."""
        budget = self.policy.budget_bytes
        self._finished_bytes = max(0, recordings_bytes(self._dir) - open_bytes)
        if self._finished_bytes + open_bytes <= budget:
            return True
        if self.policy.when_full == "delete-oldest":
            self._delete_oldest(budget - open_bytes)
            return True
        self._stop(
            f"recording stopped: {self._dir} holds {(self._finished_bytes + open_bytes) / _MB:.1f}"
            f" MB of recordings, over the budget of {self.policy.budget_mb:g} MB "
            "(when_full=stop)"
        )
        return False

    def _delete_oldest(self, room: int) -> None:
        open_path = self._rec.path if self._rec is not None else None
        finished = sorted(
            (p for p in self._dir.glob(PATTERN) if p != open_path), key=lambda p: p.name
        )
        for p in finished:
            if self._finished_bytes <= room:
                break
            try:
                size = p.stat().st_size
                p.unlink()
            except OSError as exc:
                log.warning("cannot delete old recording %s: %s", p, exc)
                continue
            self._finished_bytes -= size
            self._deleted += 1
            log.warning("deleted old recording %s (%.1f MB) to keep the budget", p, size / _MB)

    def _stop(self, reason: str) -> None:
        log.error("%s", reason)
        self._stopped = reason
        self._close_part()
        self.raw_frame = lambda t_ns, link, data: self._drop()
        self.event = lambda ev: self._drop()
        self.estimate = lambda est: self._drop()
        self.stats = lambda t_ns, stats: self._drop()

    def _drop(self) -> None:
        if not self._closed:
            self._dropped += 1

    # -- the Recorder's methods that are not plain delegations ------------------------------
    def tick(self, t_ns: int, iterations: int) -> None:
        """As Recorder.tick; limits are checked here."""
        if self._rec is None:
            self._drop()
            return
        self._rec.tick(t_ns, iterations)
        self._check(t_ns)

    def control(self, t_ns: int, action: str, config: dict[str, Any]) -> None:
        """As Recorder.control; the config is re-emitted at the head of every new part."""
        self._config = dict(config)
        if self._rec is None:
            self._drop()
            return
        self._rec.control(t_ns, action, config)

    def flush(self) -> None:
        if self._rec is not None:
            self._rec.flush()

    def close(self) -> None:
        """Finish the open part (idempotent)."""
        self._closed = True
        self._close_part()

    def __enter__(self) -> RotatingRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def path(self) -> Path:
        """The open part (or the last one)."""
        return self._rec.path if self._rec is not None else (self._last or self._dir)

    @property
    def health(self) -> RecorderHealth:
        """As Recorder.health, over every part (path: the open or last part)."""
        s = self.status
        failures = self._done_failures + self._dropped
        if self._rec is not None:
            failures += self._rec.health.write_failures
        return RecorderHealth(self.path, s.ok, s.error, s.messages, failures, s.bytes)

    @property
    def status(self) -> RecordingStatus:
        rec = self._rec
        h = rec.health if rec is not None else None
        error = self._stopped or (h.error if h is not None else None)
        open_bytes = h.bytes_written if h is not None else 0
        return RecordingStatus(
            active=rec is not None,
            path=self.path if self._last is not None else None,
            ok=error is None,
            error=error,
            messages=self._done_messages + (h.messages if h is not None else 0),
            bytes=self._done_bytes + open_bytes,
            parts=self._parts,
            deleted=self._deleted,
            dir_bytes=self._finished_bytes + open_bytes,
            budget_bytes=self.policy.budget_bytes,
            policy=self.policy,
        )
