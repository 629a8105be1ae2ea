"""Low-level reading of an MCAP file: open, validate, and walk its messages in file order.

The seeking reader (footer, summary) is tried first: it tells whether the file was
finished and gives statistics and metadata without a full pass. Messages are always read
linearly (file order is the recorded order for our recorder), which also works on a file
cut mid-write: the walk stops at the first incomplete or damaged record, every complete
message before it is kept, and `truncated`/`damage` say what happened. No MCAP record
leaves the logs room: callers get `RawMessage`.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from pathlib import Path

from logs.errors import LogError
from logs.mcap_format import MAGIC

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RawMessage:
    """One message with its channel and schema. sequence: the writer's counter (uint32)."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


def _read_errors() -> tuple[type[BaseException], ...]:
    import zstandard
    from mcap.exceptions import McapError

    return (McapError, struct.error, ValueError, KeyError, EOFError, zstandard.ZstdError)


class McapScan:
    """An MCAP file opened for reading. Raises LogError if it is missing, empty or not MCAP.

    complete: the footer and summary are readable (the file was finished).
    summary_counts: topic -> message count from the summary (complete files only).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise LogError(f"{self.path}: no such file")
        if not self.path.is_file():
            raise LogError(f"{self.path}: not a file")
        try:
            size = self.path.stat().st_size
            with open(self.path, "rb") as f:
                head = f.read(len(MAGIC))
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read ({exc.strerror or exc})") from None
        if size == 0:
            raise LogError(f"{self.path}: empty file, not an MCAP session")
        if head != MAGIC:
            raise LogError(f"{self.path}: not an MCAP file (bad magic bytes)")
        self.size_bytes = size
        self.truncated = False
        self.damage: str | None = None
        self.complete = False
        self.summary_counts: dict[str, int] = {}
        self.message_count: int | None = None
        self._metadata: dict[str, dict[str, str]] | None = None
        self.on_skip: Callable[[], object] | None = None
        self._check_header()
        self._try_summary()

    def _check_header(self) -> None:
        from mcap.records import Header
        from mcap.stream_reader import StreamReader

        first: object = None
        try:
            with open(self.path, "rb") as f:
                records = StreamReader(f, record_size_limit=self.size_bytes).records
                first = next(iter(records), None)
        except _read_errors():
            first = None
        if not isinstance(first, Header):
            raise LogError(f"{self.path}: damaged MCAP file (no readable header record)")

    def _try_summary(self) -> None:
        from mcap.reader import SeekingReader

        try:
            with open(self.path, "rb") as f:
                reader = SeekingReader(f)
                summary = reader.get_summary()
                if summary is None:
                    return
                meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except _read_errors() as exc:
            log.info("%s: no readable summary (%s); reading linearly", self.path, exc)
            return
        self.complete = True
        self._metadata = meta
        if summary.statistics is not None:
            self.message_count = int(summary.statistics.message_count)
            for cid, n in summary.statistics.channel_message_counts.items():
                ch = summary.channels.get(cid)
                if ch is not None:
                    self.summary_counts[ch.topic] = self.summary_counts.get(ch.topic, 0) + int(n)

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        """name -> {key: value}, every metadata record (linear scan on an unfinished file)."""
        if self._metadata is None:
            self._metadata = self._scan_metadata()
        return self._metadata

    def _scan_metadata(self) -> dict[str, dict[str, str]]:
        from mcap.records import Metadata
        from mcap.stream_reader import StreamReader

        meta: dict[str, dict[str, str]] = {}
        try:
            with open(self.path, "rb") as f:
                for rec in StreamReader(
                    f, emit_chunks=True, record_size_limit=self.size_bytes
                ).records:
                    if isinstance(rec, Metadata):
                        meta[rec.name] = dict(rec.metadata)
        except _read_errors():
            pass  # a cut file: keep what came before the cut
        return meta

    def messages(self, topics: Collection[str] | None = None) -> Iterator[RawMessage]:
        """Every complete message in file order (only `topics` if given; `on_skip()` is
        called for each one left out); sets truncated/damage at a cut or damage."""
        for info, log_t, pub_t, seq, data in self.records(topics):
            yield RawMessage(*info, log_t, pub_t, seq, data)

    def records(
        self, topics: Collection[str] | None = None
    ) -> Iterator[tuple[tuple[str, str, str, bytes, str], int, int, int, bytes]]:
        """As `messages`, as plain tuples (the fast path): ((topic, schema_name,
        schema_encoding, schema_data, message_encoding), log_time_ns, publish_time_ns,
        sequence, data)."""
        from logs.mcap_walk import OP_CHANNEL, OP_MESSAGE, OP_SCHEMA, WalkStop, walk

        schemas: dict[int, tuple[str, str, bytes]] = {}
        channels: dict[int, tuple[str, str, str, bytes, str]] = {}
        skipped: set[int] = set()
        on_skip = self.on_skip
        self.truncated = False
        self.damage = None
        finished = False
        try:
            with open(self.path, "rb") as f:
                for rec in walk(f, self.size_bytes):
                    if rec[0] == OP_MESSAGE:
                        cid = rec[1]
                        if cid in skipped:
                            if on_skip is not None:
                                on_skip()
                            continue
                        info = channels.get(cid)
                        if info is None:
                            raise KeyError(f"message on unknown channel {cid}")
                        yield info, rec[3], rec[4], rec[2], rec[5]
                    elif rec[0] == OP_SCHEMA:
                        schemas[rec[1]] = (rec[2], rec[3], rec[4])
                    elif rec[0] == OP_CHANNEL:
                        cid, sid, topic, encoding = rec[1:]
                        sc = schemas.get(sid, ("", "", b""))
                        channels[cid] = (topic, sc[0], sc[1], sc[2], encoding)
                        if topics is not None and topic not in topics:
                            skipped.add(cid)
                        else:
                            skipped.discard(cid)
                    else:
                        finished = True
                        break
        except WalkStop as stop:
            self.damage = stop.reason
        except KeyError as exc:
            self.damage = f"damaged record ({exc})"
        except OSError as exc:
            self.damage = f"read error: {exc.strerror or exc}"
        if finished and not self.complete and self.damage is None:
            self.damage = "file was not finished (summary or footer missing); every message intact"
        if not finished:
            self.truncated = True
            if self.damage is None:
                self.damage = "file ends without a footer (cut mid-write)"
            log.warning("%s: %s; kept every complete message before it", self.path, self.damage)
