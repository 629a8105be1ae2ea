"""A lean MCAP writer: message records packed with struct into a chunk buffer, zstd chunks.

Why not `mcap.writer.Writer`: it builds a dataclass and several small writes per message
(about 8 us each), most of the recorder's cost. Here a message is one `struct.pack` and two
bytearray appends. The file is plain MCAP (read by `mcap.reader.make_reader`):

  magic, Header, Metadata*, Schema*, Channel* (top level, before any chunk, so a cut file
  still has them), Chunk* (zstd; Message records in call order), DataEnd, summary (Schema,
  Channel, Statistics, ChunkIndex, MetadataIndex groups, SummaryOffsets), Footer, magic.

No MessageIndex records (they cost ~40% of writing and 3/4 of the file); chunk and metadata
indexes are written, so seeking readers and Foxglove still work. Not thread-safe: the
recorder serialises calls.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

MAGIC = b"\x89MCAP0\r\n"
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, seq, log, publish
MESSAGE_HEAD_BYTES = MESSAGE_HEAD.size - 9  # record length = this + len(data)
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc
_U32 = 0xFFFFFFFF


class McapChunkWriter:
    """Writes one MCAP file to `stream` (binary, positioned at 0).

    zstd_level: zstandard level of every chunk (1 is ~2x faster than 3 on JSON, ~10% larger).
    """

    def __init__(self, stream: IO[bytes], library: str, zstd_level: int = 1) -> None:
        import zstandard
        from mcap.records import Header

        self._stream = stream
        self._compress = zstandard.ZstdCompressor(level=zstd_level).compress
        self._schemas: list[object] = []
        self._channels: list[object] = []
        self._metadata_indexes: list[object] = []
        self._chunk_indexes: list[object] = []
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self._start_ns = 0
        self._end_ns = 0
        self.chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_start_ns = 0
        self._chunk_end_ns = 0
        stream.write(MAGIC)
        self._write_record(Header(profile="", library=library))

    # -- top-level records -----------------------------------------------------------------
    def _write_record(self, record: object) -> tuple[int, int]:
        """Write a mcap.records record; (offset, length)."""
        from mcap.data_stream import RecordBuilder

        b = RecordBuilder()
        record.write(b)  # type: ignore[attr-defined]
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
        self.channel_counts[cid] = 0
        self._write_record(channel)
        return cid

    # -- messages --------------------------------------------------------------------------
    def add_messages(self, n: int, start_ns: int, end_ns: int) -> None:
        """Account for `n` Message records the caller appended to `self.chunk` (packed with
        MESSAGE_HEAD, times within [start_ns, end_ns]); per-channel counts are the caller's
        to add to `channel_counts`."""
        if n <= 0:
            return
        if self._chunk_messages == 0:
            self._chunk_start_ns, self._chunk_end_ns = start_ns, end_ns
        else:
            self._chunk_start_ns = min(self._chunk_start_ns, start_ns)
            self._chunk_end_ns = max(self._chunk_end_ns, end_ns)
        if self.message_count == 0:
            self._start_ns, self._end_ns = start_ns, end_ns
        else:
            self._start_ns = min(self._start_ns, start_ns)
            self._end_ns = max(self._end_ns, end_ns)
        self._chunk_messages += n
        self.message_count += n

    def add_message(self, channel_id: int, sequence: int, t_ns: int, data: bytes) -> None:
        """One message (log and publish time t_ns) into the current chunk."""
        self.chunk += MESSAGE_HEAD.pack(
            OP_MESSAGE, MESSAGE_HEAD_BYTES + len(data), channel_id, sequence & _U32, t_ns, t_ns
        )
        self.chunk += data
        self.channel_counts[channel_id] += 1
        self.add_messages(1, t_ns, t_ns)

    def end_chunk(self) -> None:
        """Compress and write the current chunk (nothing if it holds no message)."""
        from mcap.records import ChunkIndex

        if self._chunk_messages == 0:
            self.chunk.clear()
            return
        raw = self.chunk
        packed = self._compress(raw)
        head = _CHUNK_HEAD.pack(
            OP_CHUNK,
            8 + 8 + 8 + 4 + 4 + 4 + 8 + len(packed),
            self._chunk_start_ns,
            self._chunk_end_ns,
            len(raw),
            zlib.crc32(raw),
        )
        offset = self._stream.tell()
        self._stream.write(head + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(packed)))
        self._stream.write(packed)
        length = self._stream.tell() - offset
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start_ns,
                message_end_time=self._chunk_end_ns,
                chunk_start_offset=offset,
                chunk_length=length,
                message_index_offsets={},
                message_index_length=0,
                compression="zstd",
                compressed_size=len(packed),
                uncompressed_size=len(raw),
            )
        )
        self.chunk.clear()
        self._chunk_messages = 0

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
            channel_message_counts=dict(self.channel_counts),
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
                r.write(b)  # type: ignore[attr-defined]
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
