"""Decompression bombs: files that claim or hold far more than they weigh. Every reader a
user runs (`logs info`, `logs recover`, `replay`, `analyze`) peaks at most BOMB_ALLOWANCE_MB
(100 MB) above its peak on the same recording without the bomb, keeps the messages before
the bomb and names the chunk's offset."""

from __future__ import annotations

from pathlib import Path

import pytest

from campaign.mcap_bombs import (
    BOMB_ALLOWANCE_MB,
    BOMBS,
    READERS,
    clean_peaks,
    run_measured,
    session_head,
)
from logs.reader import open_session


@pytest.fixture(scope="module")
def head(tmp_path_factory) -> tuple[bytes, int]:
    """A real short recording's data section, and its message count."""
    return session_head(tmp_path_factory.mktemp("real"))


@pytest.fixture(scope="module", params=sorted(BOMBS))
def bomb_file(request, tmp_path_factory, head) -> tuple[str, Path, int]:
    """A real recording cut after its chunks, then the bomb (as a killed writer leaves
    it); the number of good messages before the bomb."""
    data, good = head
    path = tmp_path_factory.mktemp("bombs") / f"{request.param}.mcap"
    path.write_bytes(data + BOMBS[request.param]())
    return request.param, path, good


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


@pytest.fixture(scope="module")
def clean(head, tmp_path_factory) -> dict[str, float]:
    """Each reader's peak (MB) on the recording without a bomb."""
    peaks = clean_peaks(head[0], tmp_path_factory.mktemp("no-bomb"))
    assert all(mb < 400 for mb in peaks.values()), peaks  # the readers' own needs stay modest
    return peaks


@pytest.mark.slow
@pytest.mark.parametrize("reader", list(READERS))
def test_a_bomb_costs_a_reader_little_memory(bomb_file, reader, clean, tmp_path):
    _, path, good = bomb_file
    command = READERS[reader]
    args = [a.format(f=path, d=tmp_path) for a in command]
    rc, text, peak_mb = run_measured(args, tmp_path)
    limit = clean[reader] + BOMB_ALLOWANCE_MB
    assert peak_mb < limit, (
        f"{args[:2]} peaked at {peak_mb:.0f} MB (without the bomb {clean[reader]:.0f})"
    )
    assert "Traceback" not in text
    assert rc in (0, 1, 2), text
    assert "chunk at offset" in text, text
    if command[1] == "recover":
        salvaged = open_session(tmp_path / "salvaged.mcap")
        assert sum(1 for _ in salvaged.messages()) == good
        assert salvaged.complete
