"""Recordings read by readers the project did not write: npm `@mcap/core`'s
McapIndexedReader (what the Foxglove app uses), the official Python reader, and a port of
`mcap doctor`'s checks. Node tools come from tests/js (`make node-tools`)."""

from __future__ import annotations

import json
import subprocess
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

from bridges.emulator import EmulatorConfig
from dcl_gcs.app.synthetic import run_synthetic
from logs.reader import open_session
from logs.salvage import recover
from tests.logs.conftest import record_small_session
from tests.logs.js_tools import JS, node_for
from tests.logs.mcap_doctor import doctor

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "logs" / "data" / "golden_session.mcap"


def foxglove_counts(path: Path) -> dict[str, int]:
    """Messages per topic as @mcap/core's McapIndexedReader.readMessages() reads them."""
    out = subprocess.run(
        [node_for("@mcap/core"), str(JS / "read_mcap.js"), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, f"@mcap/core failed: {out.stderr.strip()}"
    return json.loads(out.stdout)["messages"]


def python_counts(path: Path) -> dict[str, int]:
    return dict(Counter(m.topic for m in open_session(path).messages()))


def official_python_counts(path: Path) -> dict[str, int]:
    with open(path, "rb") as f:
        return dict(Counter(ch.topic for _, ch, _ in make_reader(f).iter_messages()))


@pytest.fixture(scope="module")
def live_recording(tmp_path_factory) -> Path:
    """A real session: the emulated swarm through Session and the Recorder."""
    path = tmp_path_factory.mktemp("live") / "session.mcap"
    run_synthetic(EmulatorConfig(robots=9, seed=3, rate_hz=10.0), 6.0, record_to=path)
    return path


def test_live_recording_passes_the_doctor(live_recording):
    assert doctor(live_recording) == []


def test_doctor_flags_a_recording_without_message_indexes():
    assert any("no message index" in p for p in doctor(GOLDEN))


def test_official_python_reader_reads_every_message(live_recording):
    ours = python_counts(live_recording)
    assert sum(ours.values()) > 400
    assert official_python_counts(live_recording) == ours


@pytest.mark.slow
def test_foxglove_reader_reads_every_message_of_a_live_recording(live_recording):
    ours = python_counts(live_recording)
    assert ours["/mavlink/raw"] > 100 and ours["/scene"] > 10
    assert foxglove_counts(live_recording) == ours


@pytest.mark.slow
def test_foxglove_reader_reads_a_salvaged_cut_recording(tmp_path):
    src = tmp_path / "full.mcap"
    record_small_session(src, frames=2000)
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])  # as if killed mid-write
    rep = recover(cut, tmp_path / "salvaged.mcap")
    assert rep.source_cut and rep.messages > 0
    assert doctor(rep.dst) == []
    assert foxglove_counts(rep.dst) == python_counts(rep.dst) == rep.channels
