"""What the cases share: the synthetic clock, link and swarm, a session, the loop that feeds
it timed datagrams, the CLI as a subprocess, free ports and the process's memory."""

from __future__ import annotations

import socket
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bridges.codec import ScanCounts, scan
from bridges.emulator import EmulatorConfig
from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.events import RawFrame
from dcl_gcs.timeline import with_ticks

NS = 1_000_000_000
T0_NS = 1_700_000_000_000_000_000
LINK = "udpin:127.0.0.1:14550"
KEY = bytes(range(32))
EMU = EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=0.01, seed=1)
CLI = [sys.executable, "-m", "cli.main"]


def frames(data: bytes) -> list[Any]:
    """The CRC-valid frames of one datagram."""
    return scan(data, ScanCounts())[0]


def feed(
    datagrams: Iterable[tuple[int, bytes]], session: Session, end_ns: int, t0_ns: int = T0_NS
) -> None:
    """Drive timed datagrams (times from t0_ns on) into the session with a tick every 100 ms
    of their time, and ticks on to end_ns."""
    frames = (RawFrame(t, LINK, data) for t, data in datagrams)
    drive(session, with_ticks(frames, NS // 10, t0_ns + NS // 10, end_ns))


def new_session(key: bytes | None) -> Session:
    """A session of the engine at R = 0.4 m behind an ingest (signing on when key is given)."""
    return Session(Localizer(EngineConfig(radius_m=0.4)), Ingest(IngestConfig(signing_key=key)))


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_bytes() -> int:
    """Resident set size of this process now (VmRSS of /proc/self/status)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0
