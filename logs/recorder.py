"""The session recorder: every message of a session into one chunked, zstd-compressed MCAP.

Never stops the service: an OSError (disk full, directory gone, file removed) is caught,
logged once, reported in `health`, and every later message is counted as a write failure.
A background thread ends the current chunk and flushes to the OS every `flush_interval_s`,
so a killed process loses at most about that much (`os.fsync` is not called: the OS keeps
the data when only the process dies).
"""

from __future__ import annotations

import logging
import os
import platform
import threading
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from dcl_gcs import __version__
from dcl_gcs.events import Estimate, RangeReport, TruthSample, VehicleSeen
from logs import schemas as s
from logs.foxglove import SCENE_SCHEMA, SCENE_SCHEMA_NAME, encode_scene

log = logging.getLogger(__name__)

CHUNK_SIZE_BYTES = 1 << 20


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


class Recorder:
    """Records one session to `path` (the parent directory is created if missing).

    metadata: MCAP metadata records, name -> {key: value} (e.g. {"config": {...}}); a
    "software" record (name, version) is added unless given.
    """

    def __init__(
        self, path: Path, metadata: dict[str, dict[str, str]], flush_interval_s: float = 1.0
    ) -> None:
        self._path = Path(path)
        self._lock = threading.Lock()
        self._seq = 0
        self._messages = 0
        self._failures = 0
        self._error: str | None = None
        self._closed = False
        self._bytes = 0
        self._file: IO[bytes] | None = None
        self._writer: Any = None
        self._channels: dict[str, int] = {}
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None
        self._guard(lambda: self._open(metadata))
        if self._writer is not None and flush_interval_s > 0:
            self._flusher = threading.Thread(
                target=self._flush_loop, args=(flush_interval_s,), name="mcap-flush", daemon=True
            )
            self._flusher.start()

    # -- setup ------------------------------------------------------------------------------
    def _open(self, metadata: dict[str, dict[str, str]]) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        self._path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self._path, "wb")  # noqa: SIM115 - closed in close()
        # No per-message indexes: they cost ~40% of add_message and 3/4 of the file; chunk
        # and metadata indexes stay, so seeking readers and Foxglove still work.
        writer = Writer(
            self._file,
            chunk_size=CHUNK_SIZE_BYTES,
            compression=CompressionType.ZSTD,
            index_types=IndexType.CHUNK | IndexType.METADATA,
        )
        writer.start(profile="", library=f"dcl-gcs {__version__}")
        records = dict(metadata)
        records.setdefault("software", software_metadata())
        for name, data in records.items():
            writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        for topic, (name, schema) in s.SCHEMAS.items():
            sid = writer.register_schema(name, "jsonschema", s.schema_bytes(schema))
            self._channels[topic] = writer.register_channel(topic, "json", sid)
        sid = writer.register_schema(SCENE_SCHEMA_NAME, "jsonschema", s.schema_bytes(SCENE_SCHEMA))
        self._channels[s.SCENE] = writer.register_channel(s.SCENE, "json", sid)
        self._writer = writer
        self._file.flush()  # header and metadata reach the OS at once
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

    # -- writes -----------------------------------------------------------------------------
    def _write(self, topic: str, t_ns: int, data: bytes) -> None:
        with self._lock:
            writer = self._writer
            if writer is None:
                if not self._closed:
                    self._failures += 1  # dropped after a failure
                return
            seq = self._seq
            self._seq = seq + 1
            try:
                writer.add_message(self._channels[topic], t_ns, data, t_ns, seq & 0xFFFFFFFF)
            except (OSError, ValueError) as exc:
                self._fail(exc)
                return
            self._messages += 1

    def raw_frame(self, t_ns: int, link: str, data: bytes) -> None:
        """Raw MAVLink bytes as received on `link` at `t_ns` (topic /mavlink/raw)."""
        self._write(s.RAW, t_ns, s.encode_raw(t_ns, link, data))

    def event(self, ev: RangeReport | VehicleSeen | TruthSample) -> None:
        """A domain event: /ranges, /vehicles or /truth."""
        if isinstance(ev, RangeReport):
            self._write(s.RANGES, ev.t_ns, s.encode_range(ev))
        elif isinstance(ev, VehicleSeen):
            self._write(s.VEHICLES, ev.t_ns, s.encode_vehicle(ev))
        elif isinstance(ev, TruthSample):
            self._write(s.TRUTH, ev.t_ns, s.encode_truth(ev))
        else:
            raise TypeError(f"not a recordable event: {type(ev).__name__}")

    def tick(self, t_ns: int, iterations: int) -> None:
        """The engine ran `iterations` at `t_ns` (replay re-runs each tick)."""
        self._write(s.TICKS, t_ns, s.encode_tick(t_ns, iterations))

    def control(self, t_ns: int, action: str, config: dict[str, Any]) -> None:
        """An operator action (reconfigure, reset) and the engine config after it."""
        self._write(s.CONTROL, t_ns, s.encode_control(t_ns, action, config))

    def estimate(self, est: Estimate) -> None:
        """An estimate: /estimates (exact, JSON) and /scene (foxglove.SceneUpdate)."""
        self._write(s.ESTIMATES, est.t_ns, s.encode_estimate(est))
        self._write(s.SCENE, est.t_ns, encode_scene(est))

    def stats(self, t_ns: int, stats: dict[str, Any]) -> None:
        """Vehicle and link statistics (a JSON-ready dict)."""
        self._write(s.STATS, t_ns, s.encode_stats(t_ns, stats))

    # -- flush and close --------------------------------------------------------------------
    def flush(self) -> None:
        """End the current chunk and hand everything to the OS."""
        with self._lock:
            self._flush_locked()

    def _flush_locked(self) -> None:
        writer, f = self._writer, self._file
        if writer is None or f is None:
            return

        def do() -> None:
            writer.flush()
            self._bytes = f.tell()
            if os.fstat(f.fileno()).st_nlink == 0:
                raise FileNotFoundError(f"recording file was removed: {self._path}")

        self._guard(do)

    def _flush_loop(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            self.flush()

    def close(self) -> None:
        """Finish the file (summary and footer); idempotent, never raises on I/O errors."""
        self._stop.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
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
