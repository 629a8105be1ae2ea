"""The recorded session as a source of timed events, for replay and analysis.

`iter_session_events(path)` yields, in recorded order, what replay feeds through the bridge
and the engine: RawFrame (MAVLink bytes as received), Tick, Control, and RecordedEstimate
(to compare with). With `include_events=True` it also yields the recorded domain events
(RangeReport, VehicleSeen, TruthSample), for sessions recorded without raw frames.
"""

from __future__ import annotations

import binascii
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Control, Estimate, RangeReport, RawFrame, Tick, TruthSample, VehicleSeen
from dcl_gcs.timeline import with_overrides
from logs import schemas as s
from logs.errors import LogError
from logs.reader import LogMessage, SessionLog, open_session


@dataclass(frozen=True)
class RecordedEstimate:
    """An estimate as recorded. robot_ids: (n,); position_m: (n, 2) float64, bit-exact."""

    t_ns: int
    tick: int
    method: str
    robot_ids: tuple[int, ...]
    position_m: np.ndarray = field(hash=False, compare=False)
    iterations: int
    residual_m: float
    n_edges: int
    newest_report_ns: int
    uav_ids: tuple[int, ...]

    def as_estimate(self) -> Estimate:
        return Estimate(
            t_ns=self.t_ns,
            tick=self.tick,
            method=self.method,
            robot_ids=self.robot_ids,
            position_m=self.position_m.copy(),
            iterations=self.iterations,
            residual_m=self.residual_m,
            n_edges=self.n_edges,
            newest_report_ns=self.newest_report_ns,
            uav_ids=self.uav_ids,
        )

    def differences(self, est: Estimate) -> list[str]:
        """Names of the fields where `est` differs from this one, bit for bit ([] if same)."""
        diff = [
            name
            for name in (
                "t_ns",
                "tick",
                "method",
                "iterations",
                "n_edges",
                "newest_report_ns",
            )
            if getattr(est, name) != getattr(self, name)
        ]
        if tuple(est.robot_ids) != self.robot_ids:
            diff.append("robot_ids")
        if tuple(est.uav_ids) != self.uav_ids:
            diff.append("uav_ids")
        if not _same_bits(np.float64(est.residual_m), np.float64(self.residual_m)):
            diff.append("residual_m")
        pos = np.asarray(est.position_m, dtype=np.float64)
        if pos.shape != self.position_m.shape or not _same_bits(pos, self.position_m):
            diff.append("position_m")
        return diff


def _same_bits(a: np.ndarray | np.floating, b: np.ndarray | np.floating) -> bool:
    return bool(np.array_equal(np.asarray(a).view(np.uint64), np.asarray(b).view(np.uint64)))


SessionEvent = (
    RawFrame | Tick | Control | RecordedEstimate | RangeReport | VehicleSeen | TruthSample
)

_REPLAY_TOPICS = (s.RAW, s.TICKS, s.CONTROL, s.ESTIMATES)
_EVENT_TOPICS = (s.RANGES, s.VEHICLES, s.TRUTH)


def decode_estimate(p: dict[str, Any]) -> RecordedEstimate:
    ids, pos = s.estimate_arrays(p)
    return RecordedEstimate(
        t_ns=int(p["t_ns"]),
        tick=int(p["tick"]),
        method=str(p["method"]),
        robot_ids=ids,
        position_m=pos,
        iterations=int(p["iterations"]),
        residual_m=float(p["residual_m"]),
        n_edges=int(p["n_edges"]),
        newest_report_ns=int(p["newest_report_ns"]),
        uav_ids=tuple(int(r) for r in p.get("uav_ids", ())),
    )


def decode_events(topic: str, seq: int, p: dict[str, Any]) -> list[SessionEvent]:
    """The domain values of one message ([] for a topic replay does not use); a /ranges
    message holds a datagram's reports. LogError on a malformed payload."""
    try:
        if topic == s.RAW:
            return [RawFrame(int(p["t_ns"]), str(p["link"]), s.decode_raw_data(p))]
        if topic == s.RANGES:
            return list(s.decode_ranges(p))
        if topic == s.TICKS:
            return [Tick(int(p["t_ns"]), int(p["iterations"]))]
        if topic == s.CONTROL:
            return [Control(int(p["t_ns"]), str(p["action"]), dict(p.get("config") or {}))]
        if topic == s.ESTIMATES:
            return [decode_estimate(p)]
        if topic == s.VEHICLES:
            return [s.decode_vehicle(p)]
        if topic == s.TRUTH:
            return [s.decode_truth(p)]
    except (KeyError, TypeError, ValueError, binascii.Error) as exc:
        raise LogError(f"message {seq} on {topic} has a bad payload ({exc!r})") from None
    return []


def decode_message(m: LogMessage) -> list[SessionEvent]:
    """The domain values of one decoded message (see decode_events)."""
    return decode_events(m.topic, m.seq, m.payload)


def iter_session_events(
    path: str | Path | SessionLog, *, include_events: bool = False
) -> Iterator[SessionEvent]:
    """RawFrame | Tick | Control | RecordedEstimate (and the domain events if asked), in
    recorded order. A cut file yields every complete message and then stops."""
    log = path if isinstance(path, SessionLog) else open_session(path)
    topics = _REPLAY_TOPICS + (_EVENT_TOPICS if include_events else ())
    raw_topic, a2b = s.RAW, binascii.a2b_base64
    for topic, _t, seq, p in log.payloads(topics, fast=_FAST):
        if topic == raw_topic:  # the bulk of a session: decoded inline
            if p.__class__ is RawFrame:
                yield p
                continue
            try:
                yield RawFrame(int(p["t_ns"]), str(p["link"]), a2b(p["data_b64"], strict_mode=True))
                continue
            except (KeyError, TypeError, ValueError, binascii.Error):
                pass  # decode_events says what is wrong
        yield from decode_events(topic, seq, p)


def _raw_frame(payload: bytes) -> RawFrame | None:
    """The RawFrame of a /mavlink/raw payload as the recorder writes it (None otherwise)."""
    got = s.decode_raw_written(payload)
    return None if got is None else RawFrame(*got)


_FAST = {s.RAW: _raw_frame}


def read_estimates(path: str | Path | SessionLog) -> list[RecordedEstimate]:
    """Every recorded estimate, in order."""
    log = path if isinstance(path, SessionLog) else open_session(path)
    return [
        e
        for t, _, seq, p in log.payloads([s.ESTIMATES])
        for e in decode_events(t, seq, p)
        if isinstance(e, RecordedEstimate)
    ]


def read_truth(path: str | Path | SessionLog) -> list[TruthSample]:
    """Every recorded truth sample, in order."""
    log = path if isinstance(path, SessionLog) else open_session(path)
    return [
        e
        for t, _, seq, p in log.payloads([s.TRUTH])
        for e in decode_events(t, seq, p)
        if isinstance(e, TruthSample)
    ]


def recorded_events(
    log_: SessionLog, overrides: Mapping[str, Any]
) -> tuple[Control, Iterator[Any]]:
    """The recording's first Control (its start) and everything after it, overridden. A
    recording without raw frames (made from domain events, as the golden sessions are)
    replays its recorded events instead."""
    events_only = log_.complete and log_.summary_counts.get(s.RAW, 0) == 0
    events = with_overrides(iter_session_events(log_, include_events=events_only), overrides)
    for ev in events:
        if isinstance(ev, Control):
            return ev, events
        if isinstance(ev, RawFrame | Tick):
            break
    raise ConfigError("the recording has no start record (control 'start'): it cannot be replayed")


def tick_count(path: str | Path) -> int | None:
    """Ticks in a finished recording (from its summary), None if unknown."""
    counts = open_session(path).summary_counts
    return counts.get(s.TICKS)


def tick_span_ns(src: str | Path) -> tuple[int, int]:
    """The first and last tick times of a recording (ns; (0, 0) without ticks)."""
    first = last = -1
    for _topic, _log_ns, _seq, p in open_session(src).payloads([s.TICKS]):
        t = int(p["t_ns"])
        first = t if first < 0 else min(first, t)
        last = max(last, t)
    return (first, last) if first >= 0 else (0, 0)
