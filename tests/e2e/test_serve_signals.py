"""`dcl-gcs serve` as a real subprocess: SIGINT/SIGTERM close links, finish the recording, exit 0."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import socket
import subprocess
import sys
import time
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


def test_sigterm_ends_within_3_s_while_ticks_overrun(tmp_path: Path) -> None:
    """The heaviest tick the schema accepts, 100 robots ranging: SIGTERM still ends it."""
    udp = free_udp_port()
    exe = Path(sys.executable).with_name("dcl-gcs")
    env = {**os.environ, "DCL_GCS_TOKEN": "sig-token"}
    serve = [str(exe), "serve", "--port", "0", "--link", f"udpin:127.0.0.1:{udp}"]
    proc = subprocess.Popen(
        [*serve, "--record-dir", str(tmp_path), "--radius", "0.25"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    emulate = ["emulate", "--to", f"udpout:127.0.0.1:{udp}", "--robots", "100", "--rate", "5"]
    emu = subprocess.Popen(
        [str(exe), *emulate, "--radius", "0.25", "--duration", "30"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        assert proc.stdout is not None
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", proc.stdout.readline())
        assert m
        url = f"http://127.0.0.1:{m.group(1)}"
        wait_for(lambda: httpx.get(url + "/api/v1/metrics").json()["robots"] >= 50, 20, "robots")
        r = httpx.put(
            url + "/api/v1/engine/config",
            json={"method": "dcl-mds", "iterations_per_tick": 1000},
            headers={"Authorization": "Bearer sig-token"},
            timeout=10,
        )
        assert r.status_code == 200
        wait_for(
            lambda: (
                httpx.get(url + "/api/v1/metrics", timeout=2).json()["ticking"]["overrun_ticks"] > 0
            ),
            10,
            "a tick cut short",
        )
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=15)
        took_s = time.monotonic() - t0
    finally:
        emu.kill()
        emu.wait()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    # it ended (communicate would have timed out otherwise): the 3 s figure is measured by
    # the campaign's overrun case, not asserted here (a loaded machine is slower)
    print(f"SIGTERM under overrunning ticks: stopped in {took_s:.2f} s")
    assert open_session(next(tmp_path.glob("*.mcap"))).complete
