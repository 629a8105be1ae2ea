from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from logs.errors import LogError
from logs.reader import open_session
from logs.salvage import recover
from tests.logs.conftest import record_small_session

ROOT = Path(__file__).resolve().parents[2]


def _cut(src: Path, dst: Path, keep: int) -> Path:
    dst.write_bytes(src.read_bytes()[:keep])
    return dst


def test_seeking_reader_raises_on_a_cut_file_and_ours_falls_back(tmp_path):
    src = tmp_path / "s.mcap"
    counts = record_small_session(src, frames=400)
    cut = _cut(src, tmp_path / "cut.mcap", int(src.stat().st_size * 0.6))
    with open(cut, "rb") as f, pytest.raises(Exception):  # noqa: B017 - the library's behaviour
        list(make_reader(f).iter_messages())
    log = open_session(cut)
    msgs = list(log.messages())
    assert log.truncated and not log.complete and "cut" in (log.damage or "")
    assert 0 < len(msgs) <= sum(counts.values())
    assert [m.seq for m in msgs] == list(range(len(msgs)))


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.9, 0.999])
def test_recover_keeps_every_complete_message_of_a_cut_file(tmp_path, fraction):
    src = tmp_path / "s.mcap"
    record_small_session(src, frames=300)
    full = [(m.topic, m.seq, m.payload) for m in open_session(src).messages()]
    cut = _cut(src, tmp_path / "cut.mcap", int(src.stat().st_size * fraction))
    rep = recover(cut, tmp_path / "out.mcap")
    assert rep.source_cut and rep.damage
    out = open_session(rep.dst)
    got = [(m.topic, m.seq, m.payload) for m in out.messages()]
    assert out.complete and not out.truncated
    assert got == full[: len(got)]  # a prefix, in order, payloads intact
    if fraction < 0.9:
        assert len(got) < len(full) and out.metadata
    assert rep.messages == len(got)
    assert out.metadata["config"]["method"] == "dcl-sparse"
    with open(rep.dst, "rb") as f:  # the plain reader reads the salvaged file
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(got)


def test_recover_of_an_intact_file_keeps_everything(small_session, tmp_path):
    path, counts = small_session
    rep = recover(path, tmp_path / "copy.mcap")
    assert not rep.source_cut and rep.damage is None
    assert rep.channels == {t: n for t, n in counts.items() if n}


def test_recover_refuses_to_overwrite_its_input(small_session):
    path, _ = small_session
    with pytest.raises(LogError, match="overwrite"):
        recover(path, path)


def _chunk_near(data: bytes, target: int) -> int:
    """The offset of the first Chunk record at or after `target`."""
    pos = 8
    while pos < len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x06 and pos >= target:
            return pos
        pos += 9 + length
    raise AssertionError("no chunk after the middle")


def test_damaged_chunk_stops_the_read_cleanly(tmp_path):
    src = tmp_path / "s.mcap"
    record_small_session(src, frames=300)
    data = bytearray(src.read_bytes())
    mid = _chunk_near(bytes(data), len(data) // 2) + 60  # inside its compressed records
    data[mid : mid + 16] = bytes(16)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    log = open_session(bad)
    msgs = list(log.messages())
    assert log.truncated and log.damage
    assert len(msgs) < 500


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "empty"),
        (b"hello world, not mcap", "not an MCAP"),
        (b"\x89MC", "not an MCAP"),
        (b"\x89MCAP0\r\n" + bytes(range(256)) * 4, "no readable header"),
        (b"\x89MCAP0\r\n", "no readable header"),
    ],
)
def test_not_mcap_is_a_clear_error(tmp_path, content, match):
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    with pytest.raises(LogError, match=match):
        open_session(p)


def test_missing_and_directory_are_clear_errors(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        open_session(tmp_path / "nope.mcap")
    with pytest.raises(LogError, match="not a file"):
        open_session(tmp_path)


CHILD = """
import sys, time
from pathlib import Path
from dcl_gcs.events import RangeReport
from logs.recorder import Recorder
rec = Recorder(Path(sys.argv[1]), {"config": {"method": "dcl-sparse"}})
print("ready", flush=True)
while True:
    t = time.time_ns()
    rec.raw_frame(t, "udp:1", b"\\xfd" + bytes(30))
    rec.event(RangeReport(t, 1, 2, 0.5, 0.01, "udp:1"))
    time.sleep(0.0005)
"""


@pytest.mark.slow
def test_sigkill_mid_session_then_recover_loses_at_most_about_a_second(tmp_path):
    path = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, env=env, text=True
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        time.sleep(2.6)
        killed_ns = time.time_ns()
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
    rep = recover(path, tmp_path / "recovered.mcap")
    assert rep.source_cut
    assert rep.messages > 1000
    lost_s = (killed_ns - rep.last_log_time_ns) / 1e9
    assert 0 <= lost_s <= 1.3, f"lost the last {lost_s:.2f} s"
    msgs = list(open_session(rep.dst).messages())
    assert [m.seq for m in msgs] == list(range(len(msgs)))
    assert {m.topic for m in msgs} == {"/mavlink/raw", "/ranges"}
