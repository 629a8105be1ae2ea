"""Decompression bombs: files that claim or hold far more than they weigh. Every reader a
user runs (`logs info`, `logs recover`, `replay`, `analyze`) stays under 200 MB of memory,
keeps the messages before the bomb and names the chunk's offset."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import lz4.frame
import pytest

from bridges.emulator import EmulatorConfig
from dcl_gcs.app.synthetic import run_synthetic
from logs.mcap_walk import MAX_CHUNK_BYTES
from logs.reader import open_session

ROOT = Path(__file__).resolve().parents[2]
PEAK_LIMIT_MB = 200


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


def data_section(path: Path) -> bytes:
    """The file up to its DataEnd record: magic, header, metadata, schemas, chunks."""
    data = path.read_bytes()
    pos = 8
    while data[pos] != 0x0F:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    return data[:pos]


@pytest.fixture(scope="module")
def session_head(tmp_path_factory) -> tuple[bytes, int]:
    """A real short recording's data section, and its message count."""
    path = tmp_path_factory.mktemp("real") / "real.mcap"
    run_synthetic(EmulatorConfig(robots=4, seed=2), 3.0, record_to=path)
    return data_section(path), sum(1 for _ in open_session(path).messages())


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
def bomb_file(request, tmp_path_factory, session_head) -> tuple[str, Path, int]:
    """A real recording cut after its chunks, then the bomb (as a killed writer leaves
    it); the number of good messages before the bomb."""
    head, good = session_head
    path = tmp_path_factory.mktemp("bombs") / f"{request.param}.mcap"
    path.write_bytes(head + BOMBS[request.param]())
    return request.param, path, good


# The CLI run in a child that writes its own peak RSS (VmHWM) at exit. Not ru_maxrss: a
# forked child inherits the parent's high-water mark (here pytest's), exec does not reset it.
_MEASURED_CLI = """
import atexit, os, sys
def peak():
    with open("/proc/self/status") as f:
        kb = next(line.split()[1] for line in f if line.startswith("VmHWM"))
    with open(os.environ["PEAK_FILE"], "w") as out:
        out.write(kb)
atexit.register(peak)
sys.argv = ["dcl-gcs", *sys.argv[1:]]
from dcl_gcs.app.main import main
sys.exit(main())
"""


def run_measured(args: list[str], cwd: Path) -> tuple[int, str, float]:
    """`dcl-gcs ARGS` in a child; (exit code, stdout + stderr, its peak RSS in MB)."""
    peak = cwd / "peak_kb.txt"
    proc = subprocess.run(
        [sys.executable, "-c", _MEASURED_CLI, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        cwd=cwd,
        env={**os.environ, "PEAK_FILE": str(peak)},
        timeout=300,
        check=False,
    )
    return proc.returncode, proc.stdout.decode(errors="replace"), int(peak.read_text()) / 1024


def test_bomb_files_are_small(bomb_file):
    name, path, _ = bomb_file
    assert path.stat().st_size < (3 << 20 if name.startswith("lz4") else 200_000)


def test_the_walk_keeps_what_comes_before_and_names_the_chunk(bomb_file):
    _, path, good = bomb_file
    log = open_session(path)
    got = list(log.messages())
    assert len(got) == good > 100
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
    _, path, good = bomb_file
    args = [a.format(f=path, d=tmp_path) for a in command]
    rc, text, peak_mb = run_measured(args, tmp_path)
    assert peak_mb < PEAK_LIMIT_MB, f"{args[:2]} peaked at {peak_mb:.0f} MB"
    assert "Traceback" not in text
    assert rc in (0, 1, 2), text
    assert "chunk at offset" in text, text
    if command[1] == "recover":
        salvaged = open_session(tmp_path / "salvaged.mcap")
        assert sum(1 for _ in salvaged.messages()) == good
        assert salvaged.complete
