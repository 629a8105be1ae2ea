"""Reading a recorded session: metadata and decoded messages in recorded order.

`open_session(path)` validates the file (LogError on a missing, empty or non-MCAP file);
`messages()` yields every complete message, also from a file cut mid-write (then
`truncated` is True after the iteration and `damage` says why).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from logs.scan import McapScan

log = logging.getLogger(__name__)

_U32 = 1 << 32


@dataclass(frozen=True)
class LogMessage:
    """One decoded message. seq: the recorder's counter (uint32 wrap undone); payload: JSON."""

    topic: str
    log_time_ns: int
    seq: int
    payload: dict[str, Any]


class SessionLog:
    """A session file opened for reading (see `open_session`)."""

    def __init__(self, path: str | Path) -> None:
        self._scan = McapScan(path)
        self.bad_payloads = 0

    @property
    def path(self) -> Path:
        return self._scan.path

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return self._scan.metadata

    @property
    def complete(self) -> bool:
        """The file was finished (footer and summary readable)."""
        return self._scan.complete

    @property
    def truncated(self) -> bool:
        """After iterating: the file ended (or broke) before its end-of-data record."""
        return self._scan.truncated

    @property
    def damage(self) -> str | None:
        return self._scan.damage

    @property
    def message_count(self) -> int | None:
        """Messages according to the summary (None for an unfinished file)."""
        return self._scan.message_count

    @property
    def summary_counts(self) -> dict[str, int]:
        return dict(self._scan.summary_counts)

    def messages(
        self, topics: Iterable[str] | None = None, progress: Callable[[], object] | None = None
    ) -> Iterator[LogMessage]:
        """Decoded messages in recorded order (optionally only `topics`); `progress()` is
        called once per message read, wanted or not (for a progress bar)."""
        for topic, log_time_ns, seq, payload in self.payloads(topics, progress):
            yield LogMessage(topic, log_time_ns, seq, payload)

    def payloads(
        self,
        topics: Iterable[str] | None = None,
        progress: Callable[[], object] | None = None,
        fast: Mapping[str, Callable[[bytes], Any]] | None = None,
    ) -> Iterator[tuple[str, int, int, Any]]:
        """As `messages`, as plain (topic, log_time_ns, seq, payload) tuples (the fast path).
        fast: a decoder of a topic's raw bytes, its result the payload unless it returns
        None (then the JSON is decoded as for any topic)."""
        wanted = frozenset(topics) if topics is not None else None
        fast = fast or {}
        wraps = 0
        last = -1
        loads = json.loads
        self._scan.on_skip = progress
        for info, log_time_ns, _pub, sequence, data in self._scan.records(wanted):
            seq = sequence + wraps * _U32
            if seq < last and last - seq > _U32 // 2:
                wraps += 1
                seq += _U32
            last = seq
            if progress is not None:
                progress()
            if info[4] != "json":
                continue
            if fast:
                decode = fast.get(info[0])
                if decode is not None and (value := decode(data)) is not None:
                    yield info[0], log_time_ns, seq, value
                    continue
            try:
                payload = loads(data)
            except (ValueError, UnicodeDecodeError):
                self.bad_payloads += 1
                log.warning("%s: message %d on %s is not JSON; skipped", self.path, seq, info[0])
                continue
            if payload.__class__ is not dict:
                self.bad_payloads += 1
                continue
            yield info[0], log_time_ns, seq, payload


def metadata_value(text: str) -> Any:
    """A recorded metadata value: its JSON value, or the text itself (a plain string, or
    a Python repr written by recordings before metadata was JSON)."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def open_session(path: str | Path) -> SessionLog:
    """Open a session file; LogError (one clear line) if it is not a readable MCAP file."""
    return SessionLog(path)
