"""A CSV of timestamped ranges (`logs.csv_ranges`) as a source of session events:
`dcl-gcs replay FILE.csv`. Unusable ranges are counted as rejected by the session, as from
any other source."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import chain
from pathlib import Path

from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.app.sources import with_ticks
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from logs.csv_ranges import csv_ranges
from logs.recorder import Recorder


@dataclass(frozen=True)
class CsvRun:
    session: Session
    ticks: int
    span_s: float
    wall_s: float


def replay_csv(
    path: Path,
    engine: EngineConfig,
    tick_hz: float = 10.0,
    iterations_per_tick: int = 20,
    record_to: Path | None = None,
) -> CsvRun:
    """Localize from the file's ranges, a tick every 1/tick_hz of its time."""
    recorder = Recorder(record_to, {"replay": {"source": str(path)}}) if record_to else None
    session = Session(Localizer(engine), None, recorder, iterations_per_tick)
    reports = csv_ranges(path)
    first = next(reports, None)
    if first is None:
        raise ConfigError(f"{path}: no ranges in the file")
    period_ns = round(1e9 / tick_hz)
    events = with_ticks(chain([first], reports), period_ns, first.t_ns + period_ns)
    try:
        result = drive(session, chain([session.start_control(first.t_ns)], events))
    finally:
        if recorder is not None:
            recorder.close()
    return CsvRun(session, result.counts["Tick"], result.span_s, result.wall_s)
