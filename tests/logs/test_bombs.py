"""Decompression bombs: files that claim or hold far more than they weigh. Every reader a
user runs (`logs info`, `logs recover`, `replay`, `analyze`) stays under 200 MB of memory,
keeps the messages before the bomb and names the chunk's offset."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import lz4.frame
import pytest

from logs import schemas as s
from logs.mcap_walk import MAX_CHUNK_BYTES
from logs.mcap_writer import McapChunkWriter
from logs.reader import open_session

ROOT = Path(__file__).resolve().parents[2]
DCL_GCS = Path(sys.executable).parent / "dcl-gcs"
PEAK_LIMIT_MB = 200
GOOD_MESSAGES = 20


def zstd_rle_frame(size: int) -> bytes:
    """A zstd frame of `size` zero bytes made of RLE blocks (4 bytes per 128 KiB), with the
    content size in its header: 2 GiB weigh 64 KB."""
    block = 128 << 10
    out = [struct.pack("<I", 0xFD2FB528), bytes([0xC0, 0x38]), struct.pack("<Q", size)]
    left = size
    while left > 0:
        n = min(block, left)
        left -= n
        out.append(((n << 3) | (1 << 1) | (left == 0)).to_bytes(3, "little") + b"\x00")
    return b"".join(out)


def lz4_zeros(size: int) -> bytes:
    c = lz4.frame.LZ4FrameCompressor()
    zero = bytes(1 << 20)
    parts = [c.begin()]
    parts += [c.compress(zero) for _ in range(size >> 20)]
    parts.append(c.flush())
    return b"".join(parts)


def chunk_record(declared: int, compression: str, records: bytes) -> bytes:
    c = compression.encode()
    body = (
        struct.pack("<QQQI", 1, 2, declared, 0)
        + struct.pack("<I", len(c))
        + c
        + struct.pack("<Q", len(records))
        + records
    )
    return struct.pack("<BQ", 0x06, len(body)) + body


def write_bomb(path: Path, bomb: bytes) -> None:
    """GOOD_MESSAGES valid /ticks messages in a normal chunk, then `bomb` (no footer)."""
    with open(path, "wb") as f:
        w = McapChunkWriter(f, library="bomb")
        sid = w.register_schema("dcl.Tick", "jsonschema", b"{}")
        cid = w.register_channel(s.TICKS, "json", sid)
        for k in range(GOOD_MESSAGES):
            w.add_message(cid, 1000 + k, s.encode_tick(1000 + k, 5))
        w.end_chunk()
        f.write(bomb)


BOMBS = {
    # a 64 KB file whose zstd chunk declares (and holds) 2 GiB
    "zstd-2GiB-declared": lambda: chunk_record(2 << 30, "zstd", zstd_rle_frame(2 << 30)),
    # a chunk that declares 1 MiB, whose zstd frame holds (and says it holds) 1 GiB
    "zstd-lies": lambda: chunk_record(1 << 20, "zstd", zstd_rle_frame(1 << 30)),
    # lz4 frames carry no size limit: 512 MiB in 2 MB
    "lz4-lies": lambda: chunk_record(1 << 20, "lz4", lz4_zeros(512 << 20)),
    # as large as allowed, all opcode-0 records (used to take seconds of CPU)
    "opcode0-flood": lambda: chunk_record(MAX_CHUNK_BYTES, "zstd", zstd_rle_frame(MAX_CHUNK_BYTES)),
}


@pytest.fixture(scope="module", params=sorted(BOMBS))
def bomb_file(request, tmp_path_factory) -> tuple[str, Path]:
    path = tmp_path_factory.mktemp("bombs") / f"{request.param}.mcap"
    write_bomb(path, BOMBS[request.param]())
    return request.param, path


def run_measured(args: list[str], cwd: Path) -> tuple[int, str, float]:
    """Run a command; (exit code, stdout + stderr, peak RSS of the child in MB)."""
    out = cwd / "out.txt"
    with open(out, "wb") as f:
        proc = subprocess.Popen(args, stdout=f, stderr=subprocess.STDOUT, cwd=cwd)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, out.read_text(errors="replace"), usage.ru_maxrss / 1024


def test_bomb_files_are_small(bomb_file):
    name, path = bomb_file
    assert path.stat().st_size < (3 << 20 if name.startswith("lz4") else 100_000)


def test_the_walk_keeps_what_comes_before_and_names_the_chunk(bomb_file):
    _, path = bomb_file
    log = open_session(path)
    got = list(log.messages())
    assert len(got) == GOOD_MESSAGES
    assert log.truncated
    assert log.damage is not None and "chunk at offset" in log.damage


@pytest.mark.slow
@pytest.mark.parametrize(
    "command",
    [
        ["logs", "info", "{f}", "--json"],
        ["logs", "recover", "{f}", "-o", "{d}/salvaged.mcap"],
        ["replay", "{f}", "--no-progress"],
        ["analyze", "{f}", "-o", "{d}/analysis", "--no-progress"],
    ],
    ids=lambda c: " ".join(c[:2]),
)
def test_every_reader_stays_under_200_mb(bomb_file, command, tmp_path):
    _, path = bomb_file
    args = [str(DCL_GCS), *(a.format(f=path, d=tmp_path) for a in command)]
    rc, text, peak_mb = run_measured(args, tmp_path)
    assert peak_mb < PEAK_LIMIT_MB, f"{args[1:3]} peaked at {peak_mb:.0f} MB"
    assert "Traceback" not in text
    assert rc in (0, 1, 2), text
    if command[0] == "logs":
        assert "chunk at offset" in text, text
    if command[1] == "recover":
        salvaged = open_session(tmp_path / "salvaged.mcap")
        assert sum(1 for _ in salvaged.messages()) == GOOD_MESSAGES
        assert json.dumps(salvaged.metadata)  # a finished, readable file
