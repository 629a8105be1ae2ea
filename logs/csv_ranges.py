"""A CSV of timestamped ranges, the format other tools write, read as RangeReports:

    t_s,from,to,range_m[,std_m]
    0.00,1,2,0.412
    0.05,1,3,0.398

`from`/`to` are robot ids (integers); `t_s` seconds on any clock, in time order. Rows that do
not parse stop the read with the line number; ranges that parse but are unusable (NaN,
negative) are returned as they are, for the session to count as rejected.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path

from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport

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
