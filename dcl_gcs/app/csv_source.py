"""A CSV of timestamped ranges as a source of session events (`dcl-gcs replay FILE.csv`).

The format other tools write: a header, then one range per row, in time order:

    t_s,from,to,range_m[,std_m]
    0.00,1,2,0.412
    0.05,1,3,0.398

`from`/`to` are robot ids (integers); `t_s` seconds on any clock. Rows that do not parse
stop the run with the line number; ranges that parse but are unusable (NaN, negative) are
counted as rejected by the session, as from any other source.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import chain
from pathlib import Path

from dcl_gcs.app.driver import drive
from dcl_gcs.app.session import Session
from dcl_gcs.app.sources import with_ticks
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport
from logs.recorder import Recorder

COLUMNS = ("t_s", "from", "to", "range_m")


def csv_ranges(path: Path) -> Iterator[RangeReport]:
    """The file's rows as RangeReports (t_ns from t_s); ConfigError naming the bad line."""
    try:
        f = path.open(newline="")
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror}") from None
    with f:
        rows = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (rows.fieldnames or ())]
        if missing:
            raise ConfigError(
                f"{path}: the header lacks {', '.join(missing)} (want t_s,from,to,range_m)"
            )
        last_ns = None
        for row in rows:
            line = rows.line_num
            try:
                t_ns = round(float(row["t_s"]) * 1e9)
                report = RangeReport(
                    t_ns=t_ns,
                    source_id=int(row["from"]),
                    target_id=int(row["to"]),
                    range_m=float(row["range_m"]),
                    std_m=float(row.get("std_m") or 0.0),
                    link=f"csv:{path.name}",
                )
            except (TypeError, ValueError, OverflowError):
                raise ConfigError(f"{path}:{line}: not a range row: {row}") from None
            if last_ns is not None and t_ns < last_ns:
                raise ConfigError(f"{path}:{line}: t_s goes back in time; sort the file by t_s")
            last_ns = t_ns
            yield report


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
