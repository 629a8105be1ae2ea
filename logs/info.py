"""A session file at a glance: channels with counts, duration, robots, method(s)."""

from __future__ import annotations

import binascii
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from logs import schemas as s
from logs.reader import metadata_value, open_session


@dataclass(frozen=True)
class SessionSummary:
    """channels: topic -> (schema name, message count), in first-seen order.
    start_ns/end_ns: first and last log time (-1 if no message); robots: every id seen in
    ranges, vehicles, truth or estimates; uavs: those announced or estimated as UAVs;
    methods: from the config metadata, controls and estimates, in first-seen order."""

    path: Path
    complete: bool
    damage: str | None
    size_bytes: int
    messages: int
    channels: dict[str, tuple[str, int]]
    start_ns: int
    end_ns: int
    robots: tuple[int, ...]
    uavs: tuple[int, ...]
    methods: tuple[str, ...]
    ticks: int
    has_truth: bool
    metadata: dict[str, dict[str, str]]

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_ns < 0 else (self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "complete": self.complete,
            "damage": self.damage,
            "size_bytes": self.size_bytes,
            "messages": self.messages,
            "channels": {t: {"schema": n, "messages": c} for t, (n, c) in self.channels.items()},
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "robots": list(self.robots),
            "uavs": list(self.uavs),
            "methods": list(self.methods),
            "ticks": self.ticks,
            "has_truth": self.has_truth,
            "metadata": self.metadata,
        }


def _config_method(meta: dict[str, dict[str, str]]) -> str | None:
    for record in ("config", "engine"):
        cfg = meta.get(record, {})
        for key in ("method", "engine.method"):
            if key in cfg:
                return str(metadata_value(cfg[key]))
    return None


def summarize(path: str | Path) -> SessionSummary:
    """Read the whole file once (a cut file too) and summarise it."""
    from logs.scan import McapScan

    scan = McapScan(path)
    log = open_session(path)
    channels: dict[str, list[Any]] = {}
    robots: set[int] = set()
    uavs: set[int] = set()
    methods: dict[str, None] = {}
    first = _config_method(log.metadata)
    if first:
        methods[first] = None
    start, end, n, ticks = -1, -1, 0, 0
    for raw in scan.messages():
        n += 1
        entry = channels.setdefault(raw.topic, [raw.schema_name, 0])
        entry[1] += 1
        t = raw.log_time_ns
        start = t if start < 0 else min(start, t)
        end = max(end, t)
        if raw.topic == s.TICKS:
            ticks += 1
        elif raw.topic in (s.RANGES, s.VEHICLES, s.TRUTH, s.ESTIMATES, s.CONTROL):
            try:
                p = json.loads(raw.data)
            except ValueError:
                continue
            _collect(raw.topic, p, robots, uavs, methods)
    return SessionSummary(
        path=Path(path),
        complete=scan.complete and not scan.truncated,
        damage=scan.damage,
        size_bytes=scan.size_bytes,
        messages=n,
        channels={t: (e[0], e[1]) for t, e in channels.items()},
        start_ns=start,
        end_ns=end,
        robots=tuple(sorted(robots)),
        uavs=tuple(sorted(uavs)),
        methods=tuple(methods),
        ticks=ticks,
        has_truth=s.TRUTH in channels,
        metadata=log.metadata,
    )


def _collect(
    topic: str, p: Any, robots: set[int], uavs: set[int], methods: dict[str, None]
) -> None:
    if not isinstance(p, dict):
        return
    if topic == s.RANGES:
        try:
            reports = s.decode_ranges(p)
        except (KeyError, TypeError, ValueError, binascii.Error):
            return
        for r in reports:
            robots.update((r.source_id, r.target_id))
    elif topic in (s.VEHICLES, s.TRUTH) and "robot_id" in p:
        robots.add(int(p["robot_id"]))
        if topic == s.VEHICLES and p.get("is_uav"):
            uavs.add(int(p["robot_id"]))
    elif topic == s.ESTIMATES:
        try:
            robots.update(s.estimate_robot_ids(p))
        except (KeyError, TypeError, ValueError, binascii.Error):
            return
        uavs.update(int(r) for r in p.get("uav_ids", ()))
        if "method" in p:
            methods[str(p["method"])] = None
    elif topic == s.CONTROL:
        cfg = p.get("config")
        if isinstance(cfg, dict) and "method" in cfg:
            methods[str(cfg["method"])] = None


def format_summary(sm: SessionSummary) -> str:
    """Human text for `dcl-gcs logs info`."""
    state = "complete" if sm.complete else f"CUT ({sm.damage})"
    lines = [
        f"file       {sm.path}  ({sm.size_bytes / 1e6:.2f} MB, {state})",
        f"duration   {sm.duration_s:.3f} s, {sm.messages} messages, {sm.ticks} ticks",
        f"robots     {len(sm.robots)}: {_ids(sm.robots)}"
        + (f"  (UAV {_ids(sm.uavs)})" if sm.uavs else ""),
        f"method     {', '.join(sm.methods) or 'unknown'}",
        f"truth      {'yes' if sm.has_truth else 'no'}",
        "channels",
    ]
    width = max((len(t) for t in sm.channels), default=8)
    for topic, (schema, count) in sm.channels.items():
        lines.append(f"  {topic:<{width}}  {count:>9}  {schema}")
    for name, data in sm.metadata.items():
        lines.append(f"metadata {name}: " + ", ".join(f"{k}={v}" for k, v in data.items()))
    return "\n".join(lines)


def _ids(ids: tuple[int, ...]) -> str:
    if len(ids) > 12:
        return ", ".join(map(str, ids[:12])) + ", ..."
    return ", ".join(map(str, ids)) or "-"
