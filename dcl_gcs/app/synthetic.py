"""A session without a network or a wall clock: emulator datagrams fed straight into a
Session on the emulator's own timeline, with a tick every 1/tick_hz. Deterministic, and as
fast as the machine allows (benchmarks, campaigns, fixtures)."""

from __future__ import annotations

from pathlib import Path

from bridges.emulator import EmulatorConfig, Swarm
from bridges.ingest import Ingest, IngestConfig
from dcl_gcs.app.session import Session
from dcl_gcs.engine import EngineConfig, Localizer
from logs.recorder import Recorder

LINK = "udpin:127.0.0.1:14550"
T0_NS = 1_700_000_000_000_000_000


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
        Recorder(record_to, {"synthetic": {"robots": str(emulator.robots)}}) if record_to else None
    )
    session = Session(
        Localizer(engine or EngineConfig(radius_m=emulator.radius_m)),
        Ingest(IngestConfig(signing_key=signing_key)),
        recorder,
        iterations_per_tick,
    )
    if recorder is not None:
        recorder.control(T0_NS, "start", session.control_config(session.engine.config))
    period_ns = int(1e9 / tick_hz)
    next_tick = T0_NS + period_ns
    try:
        for dg in Swarm(emulator, signing_t0_unix_ns=T0_NS).datagrams(duration_s, t0_ns=T0_NS):
            while dg.t_ns >= next_tick:
                session.tick(next_tick)
                next_tick += period_ns
            session.on_data(dg.data, dg.t_ns, LINK)
        session.tick(next_tick)
    finally:
        if recorder is not None:
            recorder.close()
    return session
