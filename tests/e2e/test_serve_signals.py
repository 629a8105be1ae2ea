"""`dcl-gcs serve` as a real subprocess: SIGINT/SIGTERM close links, finish the recording, exit 0."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from mcap.reader import make_reader

from bridges.emulator import EmulatorConfig, run_emulator
from logs.reader import open_session
from tests.e2e.conftest import free_udp_port, wait_for

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_cleanly_with_a_finished_recording(sig: int, tmp_path: Path) -> None:
    udp = free_udp_port()
    exe = Path(sys.executable).with_name("dcl-gcs")
    env = {**os.environ, "DCL_GCS_TOKEN": "sig-token", "DCL_GCS_TICK_HZ": "20"}
    proc = subprocess.Popen(
        [
            str(exe),
            "serve",
            "--port",
            "0",
            "--link",
            f"udpin:127.0.0.1:{udp}",
            "--record-dir",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line
        url = f"http://127.0.0.1:{m.group(1)}"

        async def emulate() -> int:
            stop = asyncio.Event()
            emu = EmulatorConfig(robots=9, radius_m=0.6)
            st = await run_emulator(emu, f"udpout:127.0.0.1:{udp}", stop, duration_s=1.0)
            return st.datagrams

        sent = asyncio.run(emulate())
        wait_for(
            lambda: httpx.get(url + "/api/v1/metrics").json()["counters"]["reads"] >= sent,
            5,
            "reads",
        )
        metrics = httpx.get(url + "/api/v1/metrics").json()
        assert metrics["robots"] == 9
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "stopped cleanly" in err and "Traceback" not in err
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
        again.bind(("127.0.0.1", udp))  # the link is gone with the process; port is free
    files = list(tmp_path.glob("*.mcap"))
    assert len(files) == 1
    log = open_session(files[0])
    assert log.complete and log.damage is None
    with files[0].open("rb") as f:
        reader = make_reader(f)
        n = sum(1 for _ in reader.iter_messages())
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert n == sum(summary.statistics.channel_message_counts.values())
    assert n > sent
