"""Decompression bombs: MCAP files that claim or hold far more than they weigh, and the CLI
run in a child that reports its own peak memory. Shared by the campaign's `mcap_bombs` case
and tests/logs/test_bombs.py.

    head, good = session_head(tmp)              # a real recording's data section
    path.write_bytes(head + BOMBS[name]())      # cut after its chunks, then the bomb
    rc, text, peak_mb = run_measured(["logs", "info", str(path)], tmp)
    limits = clean_peaks(head, tmp)             # each reader's peak without the bomb

A bomb passes when each reader peaks below its peak on the recording without the bomb plus
BOMB_ALLOWANCE_MB (unguarded, a 64 KB bomb took every reader to 2.2 GB).
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from logs.mcap_walk import MAX_CHUNK_BYTES

BOMB_ALLOWANCE_MB = 100  # what a bomb may add to a reader's peak on the same file without it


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
    """An lz4 frame of `size` zero bytes (lz4 frames carry no size limit)."""
    import lz4.frame

    c = lz4.frame.LZ4FrameCompressor()
    zero = bytes(1 << 20)
    parts = [c.begin()]
    parts += [c.compress(zero) for _ in range(size >> 20)]
    parts.append(c.flush())
    return b"".join(parts)


def chunk_record(declared: int, compression: str, records: bytes) -> bytes:
    """A Chunk record that declares `declared` uncompressed bytes around `records`."""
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


def session_head(directory: Path) -> tuple[bytes, int]:
    """A real short recording's data section (4 robots, 3 s), and its message count."""
    from bridges.emulator import EmulatorConfig
    from dcl_gcs.app.synthetic import run_synthetic
    from logs.reader import open_session

    path = directory / "real.mcap"
    run_synthetic(EmulatorConfig(robots=4, seed=2), 3.0, record_to=path)
    return data_section(path), sum(1 for _ in open_session(path).messages())


BOMBS: dict[str, Callable[[], bytes]] = {
    # a 64 KB file whose zstd chunk declares (and holds) 2 GiB
    "zstd-2GiB-declared": lambda: chunk_record(2 << 30, "zstd", zstd_rle_frame(2 << 30)),
    # a chunk that declares 1 MiB, whose zstd frame holds (and says it holds) 1 GiB
    "zstd-lies": lambda: chunk_record(1 << 20, "zstd", zstd_rle_frame(1 << 30)),
    # lz4 frames carry no size limit: 512 MiB in 2 MB
    "lz4-lies": lambda: chunk_record(1 << 20, "lz4", lz4_zeros(512 << 20)),
    # as large as allowed, all opcode-0 records (used to take seconds of CPU)
    "opcode0-flood": lambda: chunk_record(MAX_CHUNK_BYTES, "zstd", zstd_rle_frame(MAX_CHUNK_BYTES)),
}

# The readers a user runs on a file ({f}: the file, {d}: a scratch directory).
READERS: dict[str, list[str]] = {
    "logs info": ["logs", "info", "{f}", "--json"],
    "logs recover": ["logs", "recover", "{f}", "-o", "{d}/salvaged.mcap"],
    "replay": ["replay", "{f}", "--no-progress"],
    "analyze": ["analyze", "{f}", "-o", "{d}/analysis", "--no-progress"],
}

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
from cli.main import main
sys.exit(main())
"""


def run_measured(args: list[str], cwd: Path) -> tuple[int, str, float]:
    """`dcl-gcs ARGS` in a child; (exit code, stdout + stderr, its peak RSS in MB)."""
    peak = cwd / "peak_kb.txt"
    peak.unlink(missing_ok=True)
    proc = subprocess.run(
        [sys.executable, "-c", _MEASURED_CLI, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        cwd=cwd,
        env={**os.environ, "PEAK_FILE": str(peak)},
        timeout=300,
        check=False,
    )
    peak_mb = int(peak.read_text()) / 1024 if peak.exists() else float("inf")
    return proc.returncode, proc.stdout.decode(errors="replace"), peak_mb


def clean_peaks(head: bytes, root: Path, readers: list[str] | None = None) -> dict[str, float]:
    """Each reader's peak RSS (MB) on the recording cut after its chunks without a bomb:
    what the reader needs (a replay ticks the engine, whose compiled kernel alone is about
    60 MB), against which a bomb's cost is judged."""
    path = root / "no-bomb.mcap"
    path.write_bytes(head)
    out: dict[str, float] = {}
    for reader in readers if readers is not None else list(READERS):
        work = root / f"no-bomb-{reader.replace(' ', '-')}"
        work.mkdir(exist_ok=True)
        out[reader] = run_measured([a.format(f=path, d=work) for a in READERS[reader]], work)[2]
    return out
