"""A lean MCAP writer for the recorder: message records packed with struct into a chunk
buffer, zstd chunks, each followed by its MessageIndex records.

Why not `mcap.writer.Writer`:
  - chunks must close on a timer (the recorder ends one every flush interval, so a killed
    process loses at most about a second); `Writer` closes a chunk only by size;
  - zstd level 1 (about 2x faster than level 3 on this JSON, about 10% larger files);
  - speed: per message it is one `struct.pack` and two bytearray appends, plus two
    integers into the channel's index array, where `Writer` builds a record object and
    makes several small writes: 3.5x to 10x faster per message in four runs on the
    shared 2-core machine (0.4-1.6 us against 3.1-9.8 us; the "writer" line of
    benchmarks/bench_recorder.py, 100,000 raw-frame messages).

The file is plain MCAP, read by `mcap.reader.make_reader`, `@mcap/core`'s
`McapIndexedReader` (what Foxglove uses) and a port of `mcap doctor`'s checks
(tests/logs/test_mcap_doctor.py):

  magic, Header, Metadata*, Schema*, Channel* (top level, before any chunk, so a cut file
  still has them), (Chunk MessageIndex*)* (zstd; Message records in call order, one
  MessageIndex per channel per chunk, sorted by log time), DataEnd, summary (Schema,
  Channel, Statistics, ChunkIndex, MetadataIndex groups, SummaryOffsets), Footer, magic.

Not thread-safe: the recorder serialises calls.
"""

from __future__ import annotations

import struct
import sys
import zlib
from array import array
from collections.abc import Iterable
from typing import IO

import numpy as np

from logs.mcap_format import (
    MAGIC,
    MESSAGE_HEAD,
    MESSAGE_HEAD_BYTES,
    OP_CHUNK,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
)

_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel, records byte length
_U32 = 0xFFFFFFFF
_SWAP = sys.byteorder != "little"


class McapChunkWriter:
    """Writes one MCAP file to `stream` (binary, positioned at 0).

    zstd_level: zstandard level of every chunk (1 is ~2x faster than 3 on JSON, ~10% larger).
    The writer numbers messages (MCAP `sequence`) in append order, from 0.
    """

    def __init__(
        self,
        stream: IO[bytes],
        library: str,
        zstd_level: int = 1,
    ) -> None:
        import zstandard
        from mcap.records import Header

        self._stream = stream
        self._compress = zstandard.ZstdCompressor(level=zstd_level).compress
        self._schemas: list[object] = []
        self._channels: list[object] = []
        self._metadata_indexes: list[object] = []
        self._chunk_indexes: list[object] = []
        self._channel_counts: dict[int, int] = {}
        self.message_count = 0
        self._start_ns = 0
        self._end_ns = 0
        self._chunk = bytearray()
        self._index: dict[int, array[int]] = {}  # channel -> [t0, offset0, t1, offset1, ...]
        stream.write(MAGIC)
        self._write_record(Header(profile="", library=library))

    # -- top-level records -----------------------------------------------------------------
    def _write_record(self, record: object) -> tuple[int, int]:
        """Write a mcap.records record; (offset, length)."""
        from mcap.data_stream import RecordBuilder

        b = RecordBuilder()
        record.write(b)  # type: ignore[attr-defined]  # every mcap.records class has write(); McapRecord does not declare it
        data = b.end()
        offset = self._stream.tell()
        self._stream.write(data)
        return offset, len(data)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        from mcap.records import Metadata, MetadataIndex

        offset, length = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        from mcap.records import Schema

        sid = len(self._schemas) + 1
        schema = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write_record(schema)
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        from mcap.records import Channel

        cid = len(self._channels) + 1
        channel = Channel(
            id=cid, topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata={}
        )
        self._channels.append(channel)
        self._channel_counts[cid] = 0
        self._write_record(channel)
        return cid

    # -- messages --------------------------------------------------------------------------
    @property
    def chunk_bytes(self) -> int:
        """Uncompressed bytes in the open chunk."""
        return len(self._chunk)

    def append(self, channel_id: int, messages: Iterable[tuple[int, bytes]]) -> int:
        """Append `messages` ((t_ns, payload), log and publish time t_ns) on `channel_id` to
        the open chunk, numbered in order; the number appended. If the iterable raises, the
        messages before it stay appended (and counted). The caller ends chunks (`end_chunk`)."""
        chunk = self._chunk
        pack = MESSAGE_HEAD.pack
        index = self._index.get(channel_id)
        if index is None:
            if channel_id not in self._channel_counts:
                raise ValueError(f"unknown channel {channel_id}")
            index = self._index[channel_id] = array("Q")
        mark = index.append
        seq = self.message_count
        try:
            for t, data in messages:
                head = pack(
                    OP_MESSAGE, MESSAGE_HEAD_BYTES + len(data), channel_id, seq & _U32, t, t
                )
                pos = len(chunk)
                chunk += head
                try:
                    chunk += data
                except TypeError:
                    del chunk[pos:]
                    raise
                mark(t)
                mark(pos)
                seq += 1
        finally:
            n = seq - self.message_count
            self.message_count = seq
        return n

    def add_message(self, channel_id: int, t_ns: int, data: bytes) -> None:
        """One message (log and publish time t_ns) into the open chunk."""
        self.append(channel_id, ((t_ns, data),))

    def end_chunk(self) -> None:
        """Compress and write the open chunk and its message indexes (nothing if empty)."""
        from mcap.records import ChunkIndex

        raw = self._chunk
        if not raw:
            return
        indexes = {cid: _sorted_entries(a) for cid, a in self._index.items() if a}
        start = min(lo for _, lo, _ in indexes.values())
        end = max(hi for _, _, hi in indexes.values())
        if self._chunk_indexes:
            self._start_ns, self._end_ns = min(self._start_ns, start), max(self._end_ns, end)
        else:
            self._start_ns, self._end_ns = start, end
        packed = self._compress(raw)
        head = _CHUNK_HEAD.pack(
            OP_CHUNK, 8 + 8 + 8 + 4 + 4 + 4 + 8 + len(packed), start, end, len(raw), zlib.crc32(raw)
        )
        stream = self._stream
        offset = stream.tell()
        stream.write(head + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(packed)))
        stream.write(packed)
        chunk_length = stream.tell() - offset
        index_offsets: dict[int, int] = {}
        parts = []
        pos = offset + chunk_length
        for cid, (body, _, _) in indexes.items():
            parts.append(_INDEX_HEAD.pack(OP_MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)))
            parts.append(body)
            index_offsets[cid] = pos
            pos += _INDEX_HEAD.size + len(body)
            self._channel_counts[cid] += len(body) // 16
        stream.write(b"".join(parts))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=offset,
                chunk_length=chunk_length,
                message_index_offsets=index_offsets,
                message_index_length=pos - offset - chunk_length,
                compression="zstd",
                compressed_size=len(packed),
                uncompressed_size=len(raw),
            )
        )
        raw.clear()
        self._index.clear()

    # -- the end ---------------------------------------------------------------------------
    def finish(self) -> None:
        """End the chunk, write DataEnd, the summary and the footer (the stream stays open)."""
        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        self.end_chunk()
        self._write_record(DataEnd(data_section_crc=0))
        summary_start = self._stream.tell()
        b = RecordBuilder()
        offsets: list[SummaryOffset] = []
        stats = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._channel_counts),
            chunk_count=len(self._chunk_indexes),
            message_count=self.message_count,
            metadata_count=len(self._metadata_indexes),
            message_start_time=self._start_ns,
            message_end_time=self._end_ns,
            schema_count=len(self._schemas),
        )
        groups = (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        for opcode, records in groups:
            start = b.count
            for r in records:
                r.write(b)  # type: ignore[attr-defined]  # as in _bytes: write() is on each record class
            offsets.append(SummaryOffset(opcode, summary_start + start, b.count - start))
        offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), crc)
        self._stream.write(summary)
        self._write_record(Footer(summary_start, offset_start, crc))
        self._stream.write(MAGIC)


def _sorted_entries(entries: array[int]) -> tuple[bytes, int, int]:
    """A MessageIndex body from [t0, offset0, t1, offset1, ...]: (time, offset) uint64
    little-endian pairs sorted by time (stable: the common case is already sorted), and
    the earliest and latest time."""
    a = np.frombuffer(entries, dtype=np.uint64).reshape(-1, 2)
    t = a[:, 0]
    if t.size > 1 and bool((t[1:] < t[:-1]).any()):
        a = a[np.argsort(t, kind="stable")]
    lo, hi = int(a[0, 0]), int(a[-1, 0])
    return (a.byteswap() if _SWAP else a).tobytes(), lo, hi
