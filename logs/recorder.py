"""The session recorder: every message of a session into one chunked, zstd-compressed MCAP.

Cheap on the ingest path: `raw_frame` and `event` only queue the value (a deque append,
thread-safe); the queue is encoded and packed into the current chunk (logs.mcap_writer) by
the flush thread every `flush_interval_s`, by `flush()`/`close()`, or inline when more than
MAX_PENDING items wait. Consecutive RangeReports with the same receive time and link (one
datagram's) become one /ranges message. Recorded order (MCAP `sequence`) is call order.

Never stops the service: an OSError (disk full, directory gone, file removed) is caught,
logged once, reported in `health`, and every later message is counted as a write failure.
A background thread ends the current chunk and flushes to the OS every `flush_interval_s`,
so a killed process loses at most about that much (`os.fsync` is not called: the OS keeps
the data when only the process dies).
"""

from __future__ import annotations

import json
import logging
import os
import platform
import struct
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from itertools import groupby, pairwise
from operator import attrgetter
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from dcl_gcs import __version__
from dcl_gcs.events import Estimate, RangeColumns, RangeReport, TruthSample, VehicleSeen
from dcl_gcs.frame import SwarmFrame
from logs import foxglove
from logs import schemas as s
from logs.mcap_writer import McapChunkWriter

log = logging.getLogger(__name__)

DRAIN_EVERY_S = 0.1

CHUNK_SIZE_BYTES = 1 << 20
MAX_PENDING = 50_000  # queued items that make raw_frame/tick encode inline
SCENE_ROBOTS_PER_S = 1000  # robots drawn on /scene per second of session time, at most


def scene_interval_ns(robots: int) -> int:
    """The least session time between two /scene pictures of `robots` robots."""
    return robots * 1_000_000_000 // SCENE_ROBOTS_PER_S


_DATAGRAM = attrgetter("t_ns", "link")


@dataclass(frozen=True)
class RecorderHealth:
    """path: the file; ok: False after any failed write; error: the first failure's text;
    messages: messages handed to the file; write_failures: failed writes plus messages dropped
    after a failure; bytes_written: bytes flushed to the OS so far."""

    path: Path
    ok: bool
    error: str | None
    messages: int
    write_failures: int
    bytes_written: int


def session_path(directory: Path, now: datetime) -> Path:
    """`directory/session-YYYYmmddTHHMMSS.ffffffZ.mcap` with `now` in UTC (naive = UTC)."""
    if now.tzinfo is None:
        now = now.replace(tzinfo=UTC)
    stamp = now.astimezone(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    return Path(directory) / f"session-{stamp}.mcap"


def software_metadata() -> dict[str, str]:
    import mcap

    return {
        "name": "dcl-gcs",
        "version": __version__,
        "mcap": getattr(mcap, "__version__", "unknown"),
        "python": platform.python_version(),
    }


def metadata_text(value: Any) -> str:
    """A metadata value as text: a str as it is, anything else as JSON (None -> "null",
    True -> "true", a dict -> its JSON object; numpy values and dataclasses as in stats)."""
    return value if isinstance(value, str) else json.dumps(value, default=s.jsonable)


class _Ready(NamedTuple):
    """A message encoded at call time (ticks, controls, estimates, stats: rare, mutable input)."""

    topic: str
    t_ns: int
    data: bytes


class _Scene(NamedTuple):
    """An estimate whose scene is drawn when packed (with the ranges and truth before it)."""

    est: Estimate
    std_m: np.ndarray | None


_RECORDABLE = (RangeReport, RangeColumns, VehicleSeen, TruthSample)


def _link_code(link: str, links: list[str]) -> int:
    """The index of `link` in `links` (appended when new: a batch holds a few links)."""
    try:
        return links.index(link)
    except ValueError:
        links.append(link)
        return len(links) - 1


def _report_arrays(run: list[RangeReport], links: list[str]) -> tuple[np.ndarray, ...]:
    """(t_ns, source, target, range_m, std_m, link code) arrays of RangeReports."""
    return (
        np.array([r.t_ns for r in run], dtype=np.int64),
        np.array([r.source_id for r in run], dtype=np.int64),
        np.array([r.target_id for r in run], dtype=np.int64),
        np.array([r.range_m for r in run], dtype=np.float64),
        np.array([r.std_m for r in run], dtype=np.float64),
        np.array([_link_code(r.link, links) for r in run], dtype=np.int64),
    )


def _kind(item: Any) -> type:
    """The groups `_pack` encodes together: RangeColumns go with RangeReports."""
    cls = item.__class__
    return RangeReport if cls is RangeColumns else cls


class Recorder:
    """Records one session to `path` (the parent directory is created if missing).

    metadata: MCAP metadata records, name -> {key: value} (e.g. {"config": {...}}); a
    "software" record (name, version) is added unless given. Values are JSON-able: a str is
    stored as it is, anything else as its JSON text (`metadata_text`), never a Python repr.
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, Mapping[str, Any]],
        flush_interval_s: float = 1.0,
        frame: SwarmFrame | None = None,
    ) -> None:
        self._path = Path(path)
        self._lock = threading.Lock()
        self._messages = 0
        self._failures = 0
        self._bad_values = 0
        self._error: str | None = None
        self._closed = False
        self._bytes = 0
        self._file: IO[bytes] | None = None
        self._writer: McapChunkWriter | None = None
        self._channels: dict[str, int] = {}
        self._scene = foxglove.SceneState(frame)  # frame: /tf in the anchored NED frame
        self._scene_ns: int | None = None  # the latest estimate drawn on /scene
        self._queue: deque[Any] = deque()
        self._put = self._queue.append
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None
        self._guard(lambda: self._open(metadata))
        if self._writer is not None and flush_interval_s > 0:
            self._flusher = threading.Thread(
                target=self._flush_loop, args=(flush_interval_s,), name="mcap-flush", daemon=True
            )
            self._flusher.start()

    # -- setup ------------------------------------------------------------------------------
    def _open(self, metadata: Mapping[str, Mapping[str, Any]]) -> None:
        self._path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self._path, "wb")  # noqa: SIM115 - closed in close()
        writer = McapChunkWriter(self._file, library=f"dcl-gcs {__version__}")
        records = dict(metadata)
        records.setdefault("software", software_metadata())
        for name, data in records.items():
            writer.add_metadata(name, {str(k): metadata_text(v) for k, v in data.items()})
        for topic, (name, schema) in s.SCHEMAS.items():
            sid = writer.register_schema(name, "jsonschema", s.schema_bytes(schema))
            self._channels[topic] = writer.register_channel(topic, "json", sid)
        for topic, (name, schema) in foxglove.CHANNELS.items():
            sid = writer.register_schema(name, "jsonschema", s.schema_bytes(schema))
            self._channels[topic] = writer.register_channel(topic, "json", sid)
        self._writer = writer
        self._file.flush()  # header, metadata, schemas and channels reach the OS at once
        self._bytes = self._file.tell()

    def _guard(self, fn: Callable[[], None]) -> None:
        """Run a write; an OSError (or a closed file) marks the recorder failed, never raises."""
        try:
            fn()
        except (OSError, ValueError) as exc:
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        self._failures += 1
        if self._error is None:
            self._error = f"{type(exc).__name__}: {exc}"
            log.error("recording to %s failed, recording stops: %s", self._path, self._error)
        self._writer = None

    def _drop(self) -> None:
        """A message after a failure: counted, not written."""
        with self._lock:
            if not self._closed:
                self._failures += 1

    # -- writes (hot path: queue only) ------------------------------------------------------
    def raw_frame(self, t_ns: int, link: str, data: bytes) -> None:
        """Raw MAVLink bytes as received on `link` at `t_ns` (topic /mavlink/raw)."""
        if self._writer is None:
            self._drop()
            return
        if data.__class__ is not bytes:
            data = bytes(data)  # never keep a buffer the caller may reuse
        self._put((t_ns, link, data))
        if len(self._queue) > MAX_PENDING:
            self.drain()

    def event(self, ev: RangeReport | RangeColumns | VehicleSeen | TruthSample) -> None:
        """A domain event: /ranges (batched per datagram; RangeColumns as their reports
        would be), /vehicles or /truth."""
        cls = ev.__class__
        if (cls is RangeReport or cls is RangeColumns) and self._writer is not None:
            self._put(ev)
            return
        if (
            cls is not RangeReport
            and cls is not RangeColumns
            and cls is not VehicleSeen
            and cls is not TruthSample
            and not isinstance(ev, _RECORDABLE)
        ):
            raise TypeError(f"not a recordable event: {cls.__name__}")
        if self._writer is None:
            self._drop()
            return
        self._put(ev)

    def _ready(self, topic: str, t_ns: int, data: bytes) -> None:
        if self._writer is None:
            self._drop()
            return
        self._put(_Ready(topic, t_ns, data))
        if len(self._queue) > MAX_PENDING:
            self.drain()

    def tick(self, t_ns: int, iterations: int) -> None:
        """The engine ran `iterations` at `t_ns` (replay re-runs each tick)."""
        self._ready(s.TICKS, t_ns, s.encode_tick(t_ns, iterations))

    def control(self, t_ns: int, action: str, config: dict[str, Any]) -> None:
        """An operator action (reconfigure, reset) and the engine config after it."""
        self._ready(s.CONTROL, t_ns, s.encode_control(t_ns, action, config))

    def estimate(self, est: Estimate, std_m: np.ndarray | None = None) -> None:
        """An estimate: /estimates (exact, JSON), /scene (foxglove.SceneUpdate: robots, the
        sensing graph and truth as recorded before it; ellipses if `std_m`, (n,) or (n, 2)
        m, is given) and /tf (foxglove.FrameTransform). The picture is drawn for at most
        SCENE_ROBOTS_PER_S robots a second: each estimate up to 100 robots at 10 Hz, one
        every 10 s at 10,000 (a 10,000-robot scene costs 0.2 s or more to encode)."""
        self._ready(s.ESTIMATES, est.t_ns, s.encode_estimate(est))
        if self._writer is None:
            self._drop()
            return
        last = self._scene_ns
        if last is not None and 0 <= est.t_ns - last < scene_interval_ns(len(est.robot_ids)):
            return
        self._scene_ns = est.t_ns
        snapshot = replace(est, position_m=np.array(est.position_m, dtype=np.float64))
        self._put(_Scene(snapshot, None if std_m is None else np.array(std_m, dtype=np.float64)))

    def stats(self, t_ns: int, stats: dict[str, Any]) -> None:
        """Vehicle and link statistics (a JSON-ready dict)."""
        self._ready(s.STATS, t_ns, s.encode_stats(t_ns, stats))

    # -- encoding the queue -----------------------------------------------------------------
    def drain(self) -> None:
        """Encode every queued item into the current chunk (chunks end at CHUNK_SIZE_BYTES)."""
        with self._lock:
            self._drain_locked()

    def _drain_locked(self) -> None:
        q = self._queue
        n = len(q)
        if n == 0:
            return
        popleft = q.popleft
        items = [popleft() for _ in range(n)]
        writer = self._writer
        if writer is None:
            if not self._closed:
                self._failures += n
            return
        try:
            self._pack(writer, items)
        except (OSError, ValueError) as exc:
            self._fail(exc)

    def _pack(self, w: McapChunkWriter, items: list[Any]) -> None:
        """Append `items` in order as messages (sequence = call order); consecutive raw
        frames and a datagram's RangeReports go in one batch."""
        raw_cid, ranges_cid = self._channels[s.RAW], self._channels[s.RANGES]
        encode_raw = s.encode_raw
        before = w.message_count
        try:
            for kind, group in groupby(items, _kind):
                try:
                    if kind is tuple:
                        w.append(raw_cid, ((t, encode_raw(t, link, d)) for t, link, d in group))
                    elif kind is RangeReport:
                        w.append(ranges_cid, self._range_batches(group))
                    elif kind is _Scene:
                        for item in group:
                            self._pack_scene(w, item)
                    else:
                        for item in group:
                            topic, t, p = self._encode_other(item)
                            w.add_message(self._channels[topic], t, p)
                except (TypeError, OverflowError, struct.error, ValueError) as exc:
                    self._bad_value(kind, exc)  # the rest of this group is lost, not the session
                if w.chunk_bytes >= CHUNK_SIZE_BYTES:
                    w.end_chunk()
        finally:
            self._messages += w.message_count - before

    def _range_batches(
        self, items: Iterable[RangeReport | RangeColumns]
    ) -> Iterator[tuple[int, bytes]]:
        """One /ranges message per datagram (a run of reports with one receive time and
        link, whether they came as RangeReports or RangeColumns); notes each pair for the
        scene's graph."""
        items = list(items)
        if len(items) == 1 and items[0].__class__ is RangeColumns:  # the gateway's datagram
            one: RangeColumns = items[0]
            t = one.t_ns
            if t.size and t[0] == t[-1] and (t.size < 3 or (t == t[0]).all()):
                self._scene.note_ranges(t, one.source_id, one.target_id)
                t0 = int(t[0])
                yield (
                    t0,
                    s.encode_range_columns(
                        t0, one.link, one.source_id, one.target_id, one.range_m, one.std_m
                    ),
                )
                return
        parts: list[tuple[np.ndarray, ...]] = []
        links: list[str] = []
        run: list[RangeReport] = []
        for item in items:
            if item.__class__ is RangeReport:
                run.append(item)
                continue
            if run:
                parts.append(_report_arrays(run, links))
                run = []
            cols: RangeColumns = item  # type: ignore[assignment]
            code = _link_code(cols.link, links)
            parts.append(
                (
                    cols.t_ns,
                    cols.source_id,
                    cols.target_id,
                    cols.range_m,
                    cols.std_m,
                    np.full(len(cols), code, dtype=np.int64),
                )
            )
        if run:
            parts.append(_report_arrays(run, links))
        t, a, b, z, sd, li = (np.concatenate(c) for c in zip(*parts, strict=True))
        if t.size == 0:
            return
        self._scene.note_ranges(t, a, b)
        change = (t[1:] != t[:-1]) | (li[1:] != li[:-1])
        cuts = [0, *(np.flatnonzero(change) + 1).tolist(), int(t.size)]
        encode = s.encode_range_columns
        for lo, hi in pairwise(cuts):
            t0 = int(t[lo])
            yield t0, encode(t0, links[int(li[lo])], a[lo:hi], b[lo:hi], z[lo:hi], sd[lo:hi])

    def _pack_scene(self, w: McapChunkWriter, item: _Scene) -> None:
        for topic, data in self._scene.messages(item.est, item.std_m):
            w.add_message(self._channels[topic], item.est.t_ns, data)

    def _encode_other(self, item: Any) -> tuple[str, int, bytes]:
        if isinstance(item, _Ready):
            return item.topic, item.t_ns, item.data
        if isinstance(item, RangeReport):
            return s.RANGES, item.t_ns, s.encode_range(item)
        if isinstance(item, VehicleSeen):
            return s.VEHICLES, item.t_ns, s.encode_vehicle(item)
        if isinstance(item, TruthSample):
            self._scene.note_truth(item.robot_id, item.x_m, item.y_m)
            return s.TRUTH, item.t_ns, s.encode_truth(item)
        raise TypeError(f"not a recordable value: {type(item).__name__}")

    def _bad_value(self, kind: type, exc: BaseException) -> None:
        self._failures += 1
        self._bad_values += 1
        if self._bad_values <= 3:
            log.error("%s: a %s could not be encoded, skipped: %r", self._path, kind.__name__, exc)

    # -- flush and close --------------------------------------------------------------------
    def flush(self) -> None:
        """Encode the queue, end the current chunk and hand everything to the OS."""
        with self._lock:
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._drain_locked()
        writer, f = self._writer, self._file
        if writer is None or f is None:
            return

        def do() -> None:
            writer.end_chunk()
            f.flush()
            self._bytes = f.tell()
            if os.fstat(f.fileno()).st_nlink == 0:
                raise FileNotFoundError(f"recording file was removed: {self._path}")

        self._guard(do)

    def _flush_loop(self, interval_s: float) -> None:
        """Encode the queue every DRAIN_EVERY_S (small bursts: this thread shares the GIL
        with the engine's), end the chunk and flush every interval_s."""
        step = min(DRAIN_EVERY_S, interval_s)
        due = time.monotonic() + interval_s
        while not self._stop.wait(step):
            if time.monotonic() >= due:
                self.flush()
                due += interval_s
            else:
                self.drain()

    def close(self) -> None:
        """Finish the file (summary and footer); idempotent, never raises on I/O errors."""
        self._stop.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
            self._drain_locked()
            self._closed = True
            writer, f = self._writer, self._file

            def finish() -> None:
                if writer is not None:
                    writer.finish()
                if f is not None:
                    f.flush()
                    self._bytes = f.tell()

            self._guard(finish)
            self._writer = None
            if f is not None:
                try:
                    f.close()
                except OSError as exc:
                    self._fail(exc)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def path(self) -> Path:
        return self._path

    @property
    def health(self) -> RecorderHealth:
        return RecorderHealth(
            path=self._path,
            ok=self._error is None,
            error=self._error,
            messages=self._messages,
            write_failures=self._failures,
            bytes_written=self._bytes,
        )
