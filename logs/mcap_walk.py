"""A fast linear walk over an MCAP file: records decoded with struct, chunks decompressed
and their Message records unpacked in place (no record objects, no per-message copies but
the payload). Works on any MCAP (ours, the mcap library's), and on a cut or damaged file:
the walk raises WalkStop with what happened, after yielding everything complete before it.

Bounded whatever the file claims (decompression bombs): a chunk may declare at most
`max_chunk_bytes` uncompressed (MAX_CHUNK_BYTES by default; ours hold about 1 MiB), zstd and
lz4 decompress with that limit, and a chunk may hold only Schema, Channel and Message
records (a chunk of opcode-0 records is damage, not millions of empty records).

Yields tuples:
  (OP_SCHEMA, id, name, encoding, data)
  (OP_CHANNEL, id, schema_id, topic, message_encoding)
  (OP_MESSAGE, channel_id, sequence, log_time, publish_time, data)
  (OP_DATA_END,)        the end of the data section (DataEnd or Footer); the walk ends
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from typing import IO, Any

from logs.mcap_format import (
    CHUNK_BODY_HEAD,
    MAGIC,
    MESSAGE_BODY_HEAD,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_SCHEMA,
    RECORD_HEAD,
)

__all__ = [
    "MAX_CHUNK_BYTES",
    "OP_CHANNEL",
    "OP_DATA_END",
    "OP_MESSAGE",
    "OP_SCHEMA",
    "WalkStop",
    "walk",
]

MAX_CHUNK_BYTES = 32 << 20  # uncompressed bytes a chunk may declare (a reader holds one chunk)

_YIELDING = frozenset((OP_CHUNK, OP_MESSAGE, OP_SCHEMA, OP_CHANNEL))  # records read here
_HEAD = RECORD_HEAD
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_MSG = MESSAGE_BODY_HEAD
_CHUNK = CHUNK_BODY_HEAD
_SCHEMA_ID = struct.Struct("<H")
_CHANNEL_IDS = struct.Struct("<HH")


class WalkStop(Exception):
    """The walk ended before the end of the data section. cut: the file ends (mid-write)."""

    def __init__(self, reason: str, cut: bool) -> None:
        super().__init__(reason)
        self.reason = reason
        self.cut = cut


def _str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError("string runs past its record")
    return buf[pos + 4 : end].decode(), end


def _schema(body: bytes) -> tuple[Any, ...]:
    (sid,) = _SCHEMA_ID.unpack_from(body, 0)
    name, pos = _str(body, 2)
    encoding, pos = _str(body, pos)
    (n,) = _U32.unpack_from(body, pos)
    return (OP_SCHEMA, sid, name, encoding, bytes(body[pos + 4 : pos + 4 + n]))


def _channel(body: bytes) -> tuple[Any, ...]:
    cid, sid = _CHANNEL_IDS.unpack_from(body, 0)
    topic, pos = _str(body, 4)
    encoding, pos = _str(body, pos)
    return (OP_CHANNEL, cid, sid, topic, encoding)


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    """At most `size` + 1 bytes of the chunk's records (more means the size lies)."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        # stream_reader never allocates what the frame header claims, unlike decompress()
        with zstandard.ZstdDecompressor().stream_reader(data) as r:
            return r.read(size + 1)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1))
    raise ValueError(f"unknown chunk compression {compression!r}")


def _chunk_records(
    body: bytes, offset: int, validate_crcs: bool, max_bytes: int
) -> Iterator[tuple[Any, ...]]:
    at = f"chunk at offset {offset}"
    _start, _end, size, crc = _CHUNK.unpack_from(body, 0)
    if size > max_bytes:
        raise WalkStop(
            f"{at} declares {size} bytes uncompressed, above the limit of {max_bytes}", cut=False
        )
    compression, pos = _str(body, 28)
    (n,) = _U64.unpack_from(body, pos)
    pos += 8
    if pos + n > len(body):
        raise WalkStop(f"damaged {at} (records run past the chunk)", cut=False)
    try:
        buf = _decompress(compression, body[pos : pos + n], size)
    except Exception as exc:  # zstd/lz4 raise their own types
        raise WalkStop(f"damaged {at} ({type(exc).__name__}: {exc})", cut=False) from None
    if len(buf) != size:
        what = (
            f"decompresses to more than the {size} bytes it declares"
            if len(buf) > size
            else f"{len(buf)} bytes, expected {size}"
        )
        raise WalkStop(f"damaged {at} ({what})", cut=False)
    if validate_crcs and crc != 0 and zlib.crc32(buf) != crc:
        raise WalkStop(f"damaged {at} (CRC mismatch): uncompressed data CRC differs", cut=False)
    pos, end = 0, len(buf)
    head, unpack_msg = _HEAD.unpack_from, _MSG.unpack_from
    while pos < end:
        if pos + 9 > end:
            raise WalkStop(f"damaged {at} (a record header runs past the chunk)", cut=False)
        op, length = head(buf, pos)
        start = pos + 9
        pos = start + length
        if pos > end:
            raise WalkStop(f"damaged {at} (a record runs past the chunk)", cut=False)
        if op == OP_MESSAGE:
            cid, seq, log_t, pub_t = unpack_msg(buf, start)
            yield (OP_MESSAGE, cid, seq, log_t, pub_t, buf[start + 22 : pos])
        elif op == OP_SCHEMA:
            yield _schema(buf[start:pos])
        elif op == OP_CHANNEL:
            yield _channel(buf[start:pos])
        else:
            raise WalkStop(f"damaged {at} (opcode {op:#x} inside a chunk)", cut=False)


def walk(
    f: IO[bytes], size: int, validate_crcs: bool = True, max_chunk_bytes: int = MAX_CHUNK_BYTES
) -> Iterator[tuple[Any, ...]]:
    """Every schema, channel and message of the MCAP stream `f` (of `size` bytes) in file
    order, then (OP_DATA_END,). Raises WalkStop at a cut, damage or an oversized chunk."""
    if f.read(len(MAGIC)) != MAGIC:
        raise WalkStop("not an MCAP file (bad magic bytes)", cut=False)
    pos = len(MAGIC)
    while True:
        head = f.read(9)
        if not head:
            raise WalkStop("file ends between records (cut mid-write)", cut=True)
        if len(head) < 9:
            raise WalkStop("file ends inside a record (cut mid-write)", cut=True)
        op, length = _HEAD.unpack(head)
        if op == 0 or length > size:
            raise WalkStop(f"damaged record (opcode {op:#x}, length {length})", cut=False)
        offset = pos
        pos += 9 + length
        if op in (OP_DATA_END, OP_FOOTER):
            yield (OP_DATA_END,)
            return
        if op not in _YIELDING and pos <= size:  # index, metadata, unknown...: skip it
            f.seek(length, 1)
            continue
        body = f.read(length)
        if len(body) < length:
            raise WalkStop("file ends inside a record (cut mid-write)", cut=True)
        try:
            if op == OP_CHUNK:
                yield from _chunk_records(body, offset, validate_crcs, max_chunk_bytes)
            elif op == OP_MESSAGE:
                cid, seq, log_t, pub_t = _MSG.unpack_from(body, 0)
                yield (OP_MESSAGE, cid, seq, log_t, pub_t, body[22:])
            elif op == OP_SCHEMA:
                yield _schema(body)
            elif op == OP_CHANNEL:
                yield _channel(body)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            raise WalkStop(f"damaged record ({type(exc).__name__}: {exc})", cut=False) from None
