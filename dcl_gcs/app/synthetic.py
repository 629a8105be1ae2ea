"""A session without a network or a wall clock: the emulator's datagrams driven straight
into a Session on the emulator's own timeline (`sources.synthetic_events`). Deterministic,
and as fast as the machine allows (benchmarks, campaigns, fixtures)."""

from __future__ import annotations

from itertools import chain
from pathlib import Path

from bridges.emulator import EmulatorConfig, make_swarm
from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.app.sources import LINK, T0_NS, synthetic_events
from dcl_gcs.engine import EngineConfig, Localizer
from logs.recorder import Recorder

__all__ = ["LINK", "T0_NS", "run_synthetic"]


def run_synthetic(
    emulator: EmulatorConfig,
    duration_s: float,
    engine: EngineConfig | None = None,
    tick_hz: float = 10.0,
    iterations_per_tick: int = 20,
    record_to: Path | None = None,
    signing_key: bytes | None = None,
) -> Session:
    """Run the session; returns it (its recorder, if any, is closed)."""
    recorder = (
        Recorder(record_to, {"synthetic": {"robots": emulator.robots}}) if record_to else None
    )
    session = Session(
        Localizer(engine or EngineConfig(radius_m=emulator.radius_m)),
        Ingest(IngestConfig(signing_key=signing_key)),
        recorder,
        iterations_per_tick,
        views=False,
    )
    events = synthetic_events(
        make_swarm(emulator, signing_t0_unix_ns=T0_NS), duration_s, T0_NS, tick_hz
    )
    try:
        drive(session, chain([session.start_control(T0_NS)], events), batch_frames=True)
    finally:
        if recorder is not None:
            recorder.close()
    return session
