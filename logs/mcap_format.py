"""The MCAP constants the logs room uses, in one place (opcodes from `mcap.opcode`).

Record framing: opcode (uint8), record length (uint64), body. Inside a chunk the records
are framed the same way. Layouts below are the bodies' fixed-size heads (little-endian).
"""

from __future__ import annotations

import struct

from mcap.opcode import Opcode

MAGIC = b"\x89MCAP0\r\n"

OP_FOOTER = int(Opcode.FOOTER)
OP_SCHEMA = int(Opcode.SCHEMA)
OP_CHANNEL = int(Opcode.CHANNEL)
OP_MESSAGE = int(Opcode.MESSAGE)
OP_CHUNK = int(Opcode.CHUNK)
OP_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
OP_CHUNK_INDEX = int(Opcode.CHUNK_INDEX)
OP_DATA_END = int(Opcode.DATA_END)

RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length
MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
MESSAGE_HEAD_BYTES = MESSAGE_HEAD.size - RECORD_HEAD.size  # record length = this + len(data)
MESSAGE_BODY_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time
CHUNK_BODY_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, CRC
