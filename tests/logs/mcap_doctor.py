"""A port of `mcap doctor`'s structural checks (the Go CLI cannot be installed here), for
tests: every problem it finds is a line in the returned list ([] for a sound file).

Checks: magic at both ends; the footer's summary offsets; SummaryOffset groups; every
ChunkIndex against its Chunk (offset, length, times, sizes, compression); MessageIndex
records present for every channel of every chunk, sorted by log time, each entry pointing
at a message of its channel and time, every message indexed; message times inside their
chunk's range; channels and schemas defined before use; Statistics counts and times.
"""

from __future__ import annotations

import io
import struct
from collections import Counter, defaultdict
from pathlib import Path
from typing import TypeVar

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    Footer,
    McapRecord,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
R = TypeVar("R", bound=McapRecord)


def _parse(cls: type[R], body: bytes) -> R:
    """One record of type `cls` from its body (the bytes after opcode and length)."""
    # mcap's McapRecord base declares no read(); every record class has one (a staticmethod)
    record: R = cls.read(ReadDataStream(io.BytesIO(body)))  # type: ignore[attr-defined]
    return record


def _records(buf: bytes, start: int, end: int) -> list[tuple[int, int, int, bytes]]:
    """(offset, opcode, record length, body) of each record in buf[start:end]."""
    out = []
    pos = start
    while pos < end:
        op, length = struct.unpack_from("<BQ", buf, pos)
        out.append((pos, op, 9 + length, buf[pos + 9 : pos + 9 + length]))
        pos += 9 + length
    return out


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    if chunk.compression == "":
        return chunk.data
    import lz4.frame

    return lz4.frame.decompress(chunk.data)


def doctor(path: Path) -> list[str]:
    buf = Path(path).read_bytes()
    problems: list[str] = []
    if buf[:8] != MAGIC or buf[-8:] != MAGIC:
        return ["bad magic at the start or the end"]
    footer_at = len(buf) - 8 - 29
    footer = _parse(Footer, buf[footer_at + 9 : footer_at + 29])
    data_end = footer.summary_start or footer_at
    records = _records(buf, 8, data_end)
    schemas: set[int] = set()
    channels: dict[int, Channel] = {}
    chunks: dict[int, tuple[Chunk, int]] = {}
    counts: Counter[int] = Counter()
    metadata = 0
    times: list[int] = []
    index_after: dict[int, dict[int, tuple[int, MessageIndex]]] = defaultdict(dict)
    last_chunk = -1
    found_in: dict[int, dict[int, list[tuple[int, int]]]] = {}

    def define(op: int, body: bytes) -> None:
        if op == Opcode.SCHEMA:
            schemas.add(_parse(Schema, body).id)
        elif op == Opcode.CHANNEL:
            ch = _parse(Channel, body)
            if ch.schema_id and ch.schema_id not in schemas:
                problems.append(f"channel {ch.id} uses undefined schema {ch.schema_id}")
            channels[ch.id] = ch

    for pos, op, length, body in records:
        define(op, body)
        if op == Opcode.METADATA:
            _parse(Metadata, body)
            metadata += 1
        elif op == Opcode.CHUNK:
            chunk = _parse(Chunk, body)
            chunks[pos] = (chunk, length)
            last_chunk = pos
            found_in[pos] = _chunk_messages(pos, chunk, channels, define, problems, counts, times)
        elif op == Opcode.MESSAGE_INDEX:
            mi = _parse(MessageIndex, body)
            index_after[last_chunk][mi.channel_id] = (pos, mi)
        elif op == Opcode.MESSAGE:
            problems.append(f"message outside a chunk at {pos}")
    for pos, found in found_in.items():
        indexes = index_after.get(pos, {})
        for cid, entries in found.items():
            if cid not in indexes:
                problems.append(f"chunk {pos}: no message index for channel {cid}")
                continue
            recs = list(indexes[cid][1].records)
            if [t for t, _ in recs] != sorted(t for t, _ in recs):
                problems.append(f"chunk {pos}: message index of channel {cid} not sorted")
            if sorted(recs) != sorted(entries):
                problems.append(f"chunk {pos}: message index of channel {cid} != its messages")
        for cid in set(indexes) - set(found):
            problems.append(f"chunk {pos}: message index for channel {cid} without messages")
    problems += _check_summary(buf, footer, footer_at, chunks, index_after, counts, times)
    stats_expected = {
        "schema_count": len(schemas),
        "channel_count": len(channels),
        "chunk_count": len(chunks),
        "metadata_count": metadata,
    }
    return problems + _check_statistics(buf, footer, footer_at, stats_expected, counts, times)


def _chunk_messages(pos, chunk, channels, define, problems, counts, times):
    """channel -> [(log time, offset)] of the chunk's messages, checked as they come."""
    raw = _decompress(chunk)
    if len(raw) != chunk.uncompressed_size:
        problems.append(f"chunk {pos}: {len(raw)} bytes, declares {chunk.uncompressed_size}")
    found: dict[int, list[tuple[int, int]]] = defaultdict(list)
    for off, op, _l, body in _records(raw, 0, len(raw)):
        define(op, body)
        if op != Opcode.MESSAGE:
            continue
        cid, _seq, log_t, _pub = struct.unpack_from("<HIQQ", body, 0)
        if cid not in channels:
            problems.append(f"chunk {pos}: message on undefined channel {cid}")
        if not chunk.message_start_time <= log_t <= chunk.message_end_time:
            problems.append(f"chunk {pos}: message time {log_t} outside the chunk's range")
        found[cid].append((log_t, off))
        counts[cid] += 1
        times.append(log_t)
    return found


def _summary_records(buf: bytes, footer: Footer, footer_at: int):
    if not footer.summary_start:
        return []
    end = footer.summary_offset_start or footer_at
    return _records(buf, footer.summary_start, end)


def _check_summary(buf, footer, footer_at, chunks, index_after, counts, times) -> list[str]:
    problems = []
    if not footer.summary_start:
        return ["no summary section"]
    recs = _summary_records(buf, footer, footer_at)
    by_op: dict[int, list[tuple[int, int]]] = defaultdict(list)
    for pos, op, length, _b in recs:
        by_op[op].append((pos, length))
    if footer.summary_offset_start:
        for _pos, op, _l, body in _records(buf, footer.summary_offset_start, footer_at):
            if op != Opcode.SUMMARY_OFFSET:
                problems.append(f"record {op:#x} among the summary offsets")
                continue
            so = _parse(SummaryOffset, body)
            group = by_op.get(so.group_opcode, [])
            start = min((p for p, _ in group), default=so.group_start)  # empty: length 0
            total = sum(n for _, n in group)
            if (start, total) != (so.group_start, so.group_length):
                problems.append(f"summary offset of group {so.group_opcode:#x} is wrong")
    seen = 0
    for _pos, op, _l, body in recs:
        if op != Opcode.CHUNK_INDEX:
            continue
        seen += 1
        ci = _parse(ChunkIndex, body)
        got = chunks.get(ci.chunk_start_offset)
        if got is None:
            problems.append(f"chunk index points at {ci.chunk_start_offset}: no chunk there")
            continue
        chunk, length = got
        if length != ci.chunk_length:
            problems.append(f"chunk index length {ci.chunk_length} != chunk record {length}")
        if (chunk.message_start_time, chunk.message_end_time) != (
            ci.message_start_time,
            ci.message_end_time,
        ):
            problems.append(f"chunk index times differ from chunk {ci.chunk_start_offset}")
        if (ci.compression, ci.compressed_size, ci.uncompressed_size) != (
            chunk.compression,
            len(chunk.data),
            chunk.uncompressed_size,
        ):
            problems.append(f"chunk index sizes differ from chunk {ci.chunk_start_offset}")
        indexes = index_after.get(ci.chunk_start_offset, {})
        if {c: p for c, (p, _) in indexes.items()} != dict(ci.message_index_offsets):
            problems.append(f"chunk index message_index_offsets wrong ({ci.chunk_start_offset})")
        span = sum(len(mi.records) * 16 + 15 for _, mi in indexes.values())
        if span != ci.message_index_length:
            problems.append(f"chunk index message_index_length wrong ({ci.chunk_start_offset})")
    if seen != len(chunks):
        problems.append(f"{seen} chunk indexes for {len(chunks)} chunks")
    return problems


def _check_statistics(buf, footer, footer_at, expected, counts, times) -> list[str]:
    stats = [
        _parse(Statistics, body)
        for _p, op, _l, body in _summary_records(buf, footer, footer_at)
        if op == Opcode.STATISTICS
    ]
    if len(stats) != 1:
        return [f"{len(stats)} statistics records"]
    st = stats[0]
    problems = [
        f"statistics {k} = {getattr(st, k)}, counted {v}"
        for k, v in expected.items()
        if getattr(st, k) != v
    ]
    if st.message_count != sum(counts.values()):
        problems.append(f"statistics message_count {st.message_count} != {sum(counts.values())}")
    if {c: n for c, n in st.channel_message_counts.items() if n} != dict(counts):
        problems.append("statistics channel_message_counts differ from the messages")
    if times and (st.message_start_time, st.message_end_time) != (min(times), max(times)):
        problems.append("statistics message start/end times differ from the messages")
    return problems
