"""A live session (service + emulator over UDP) recorded to MCAP, then replayed bit for bit;
and a recording service killed with SIGKILL, then salvaged."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from mcap.reader import make_reader

from bridges.emulator import EmulatorConfig, run_emulator
from campaign.faults import record_then_kill
from cli.main import main
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.driver import drive
from dcl_gcs.app.replay import ReplayOptions, ReplayResult, Verifier, replay_file, replay_session
from dcl_gcs.app.service import live_service
from logs.reader import open_session
from logs.replay_source import iter_session_events, read_estimates
from logs.salvage import recover
from tests.e2e.conftest import free_udp_port

pytestmark = pytest.mark.slow


async def live_session(tmp: Path, seconds: float, noise: float = 0.01) -> Path:
    port = free_udp_port()
    service = live_service(
        ServiceConfig(links=(f"udpin:127.0.0.1:{port}",), port=0, record=True, record_dir=str(tmp))
    )
    stop = asyncio.Event()
    task = await service.start(stop)
    recording = service.recording.status().path
    assert recording is not None  # record=True: a file is open
    path = Path(recording)
    emu = EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=noise, seed=3)
    await run_emulator(emu, f"udpout:127.0.0.1:{port}", asyncio.Event(), duration_s=seconds)
    await asyncio.sleep(0.3)
    stop.set()
    await task
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return asyncio.run(live_session(tmp_path_factory.mktemp("rec"), 3.0))


def test_recording_has_the_channels_and_schemas_a_plain_mcap_reader_sees(recording: Path) -> None:
    with recording.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        by_topic = {summary.channels[cid].topic: n for cid, n in counts.items()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert schemas["/scene"] == "foxglove.SceneUpdate"
    for topic in ("/mavlink/raw", "/ranges", "/estimates", "/truth", "/stats", "/ticks"):
        assert by_topic.get(topic, 0) > 0, topic
    assert all(summary.channels[cid].message_encoding == "json" for cid in summary.channels)
    assert meta["software"]["name"] == "dcl-gcs" and "engine" in meta
    assert by_topic["/ticks"] >= 25  # about 10 Hz over 3 s


def test_replay_verify_is_bit_identical(recording: Path) -> None:
    result = replay_file(recording, ReplayOptions(verify=True))
    assert result.compared >= 25 and result.compared == result.ticks
    assert result.mismatches == 0, result.first_mismatch
    assert result.final_ale is not None


def test_verify_notices_a_different_engine(recording: Path) -> None:
    session, events = replay_session(
        open_session(recording), ReplayOptions(overrides={"seed": 12345})
    )
    result = ReplayResult()
    drive(session, events, observe=Verifier(session, result))
    # every estimate that places a robot differs (its random start is the seed's); a tick
    # before the first range places none, the same under any seed
    placed = sum(1 for e in read_estimates(recording) if e.robot_ids)
    assert placed > 0 and result.mismatches >= placed


def test_replay_cli_verify_and_rerun(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(recording), "--verify", "--no-progress"]) == 0
    assert "bit-identical" in capsys.readouterr().out
    assert (
        main(
            [
                "replay",
                str(recording),
                "--methods",
                "baseline",
                "-o",
                str(tmp_path),
                "--no-progress",
            ]
        )
        == 0
    )
    out = next(tmp_path.glob("*.mcap"))
    assert {e.method for e in iter_session_events(out) if hasattr(e, "method")} == {"baseline"}
    assert main(["replay", str(recording), "--verify", "--alpha", "0.9"]) == 2


def test_replay_of_a_missing_or_bad_file_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    for path in (bad, tmp_path / "missing.mcap"):
        assert main(["replay", str(path), "--verify"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("dcl-gcs replay: error:")


def test_sigkill_mid_session_then_recover_loses_at_most_about_a_second(tmp_path: Path) -> None:
    cut, killed_ns = record_then_kill(tmp_path, 3.5)
    fixed = tmp_path / "fixed.mcap"
    report = recover(cut, fixed)
    assert report.messages > 0  # how many depends on the machine's speed; time lost does not
    log = open_session(fixed)
    last_ns = max(m.log_time_ns for m in log.messages())
    assert log.complete
    assert killed_ns - last_ns < 1.6e9, f"lost {(killed_ns - last_ns) / 1e9:.2f} s"
    assert replay_file(fixed, ReplayOptions(verify=True)).mismatches == 0
