"""Salvage of a cut or damaged session file: every complete message into a new, finished MCAP.

Schemas, channels, metadata, log/publish times and sequence numbers are kept as recorded,
so the salvaged file replays exactly like the part of the session that survived.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from logs.errors import LogError
from logs.scan import McapScan

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RecoverReport:
    """messages: kept; channels: topic -> kept count; source_cut: the source was unfinished
    or damaged; damage: why it stopped (None for an intact source); last_log_time_ns: the
    newest kept message's time (-1 if none)."""

    src: Path
    dst: Path
    messages: int
    channels: dict[str, int]
    source_cut: bool
    damage: str | None
    last_log_time_ns: int


def recover(src: str | Path, dst: str | Path) -> RecoverReport:
    """Copy every complete message of `src` into a finished MCAP at `dst`."""
    from mcap.writer import CompressionType, Writer

    src, dst = Path(src), Path(dst)
    if src.resolve() == dst.resolve():
        raise LogError(f"recover would overwrite its input {src}; choose another -o")
    scan = McapScan(src)
    counts: dict[str, int] = {}
    schema_ids: dict[tuple[str, str, bytes], int] = {}
    channel_ids: dict[tuple[str, str, int], int] = {}
    last = -1
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        with open(dst, "wb") as f:
            writer = Writer(f, compression=CompressionType.ZSTD)
            writer.start(profile="", library="dcl-gcs logs recover")
            for name, data in scan.metadata.items():
                writer.add_metadata(name, data)
            for m in scan.messages():
                skey = (m.schema_name, m.schema_encoding, m.schema_data)
                sid = schema_ids.get(skey)
                if sid is None:
                    sid = 0 if not m.schema_name else writer.register_schema(*skey)
                    schema_ids[skey] = sid
                ckey = (m.topic, m.message_encoding, sid)
                cid = channel_ids.get(ckey)
                if cid is None:
                    cid = channel_ids[ckey] = writer.register_channel(
                        m.topic, m.message_encoding, sid
                    )
                writer.add_message(cid, m.log_time_ns, m.data, m.publish_time_ns, m.sequence)
                counts[m.topic] = counts.get(m.topic, 0) + 1
                last = max(last, m.log_time_ns)
            writer.finish()
    except OSError as exc:
        raise LogError(f"cannot write {dst}: {exc.strerror or exc}") from None
    report = RecoverReport(
        src=src,
        dst=dst,
        messages=sum(counts.values()),
        channels=counts,
        source_cut=scan.truncated or not scan.complete,
        damage=scan.damage,
        last_log_time_ns=last,
    )
    log.info("recovered %d messages from %s into %s", report.messages, src, dst)
    return report
