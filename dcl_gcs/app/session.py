"""The session: one pipeline from received bytes to published estimates.

Every source (live links, a recording, the synthetic swarm, a CSV of ranges) drives a
`Session` through the same events (`dcl_gcs.app.driver.dispatch`): `RawFrame` (bytes as
received), the decoded domain events, `Tick` (run the engine) and `Control` (start,
reconfigure, reset). Every call that changes state is recorded first, so a recording
replays to bit-identical estimates.

A session is driven from one thread at a time. Other threads read `view`, an immutable
snapshot replaced after every tick.
"""

from __future__ import annotations

import logging
from collections import Counter, deque
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from bridges.links import is_stream_link
from dcl_gcs import __version__
from dcl_gcs.engine import (
    EdgeTable,
    EdgeView,
    EngineConfig,
    Localizer,
    check_iterations,
    engine_config_from_dict,
)
from dcl_gcs.engine import engine_config_to_dict as engine_dict
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import (
    Control,
    Estimate,
    Event,
    RangeColumns,
    RangeReport,
    RawFrame,
    TruthSample,
    VehicleSeen,
)
from dcl_gcs.fused_step import kernel_name
from dcl_gcs.scoring import Scored, Scorer, TruthTrack

if TYPE_CHECKING:
    from bridges.ingest import Decoded, Route
    from bridges.stats import IngestReport, VehicleReport

log = logging.getLogger(__name__)

REPORTS_EVERY_NS = 500_000_000
LAND_COLUMNS_AT = 100_000  # ranges received as columns that are landed without waiting
_COLUMNS = ("t_ns", "source_id", "target_id", "range_m", "std_m")
DEFAULT_CHUNK_ITERATIONS = 20  # = the default iterations per tick: one solve unless more are asked


class IngestLike(Protocol):
    def feed(self, data: bytes, t_ns: int, link: str, peer: Hashable = None) -> Decoded: ...
    def feed_stream(self, data: bytes, t_ns: int, link: str, peer: Hashable = None) -> Decoded: ...
    def feed_batch(
        self,
        datagrams: Sequence[bytes],
        t_ns: Sequence[int],
        links: Sequence[str],
        peers: Sequence[Hashable] | None = None,
        joined: bool = False,
    ) -> list[Decoded]: ...
    def stats(self, now_ns: int) -> IngestReport: ...
    def vehicles(self, now_ns: int) -> tuple[VehicleReport, ...]: ...
    def altitude_m(self, system_id: int) -> float | None: ...
    def local_position_m(self, system_id: int) -> tuple[float, float] | None: ...
    def routes(self, now_ns: int) -> Mapping[int, Route]: ...
    def forget(self, link: str, peer: Hashable = None) -> None: ...


class RecorderLike(Protocol):
    def raw_frame(self, t_ns: int, link: str, data: bytes) -> None: ...
    def event(self, ev: RangeReport | RangeColumns | VehicleSeen | TruthSample) -> None: ...
    def tick(self, t_ns: int, iterations: int) -> None: ...
    def control(self, t_ns: int, action: str, config: dict[str, Any]) -> None: ...
    def estimate(self, est: Estimate, std_m: np.ndarray | None = None) -> None: ...
    def stats(self, t_ns: int, stats: dict[str, Any]) -> None: ...
    def close(self) -> None: ...


@dataclass
class Counters:
    frames: int = 0
    bytes: int = 0
    ranges: int = 0
    vehicles_seen: int = 0
    truth_samples: int = 0
    ticks: int = 0
    cut_ticks: int = 0
    rejected: Counter[str] = field(default_factory=Counter)


@dataclass(frozen=True)
class SessionView:
    """What the session looked like after its latest tick (safe to read from any thread).

    estimate: the latest tick's (before the first tick, the engine's start); edge_table:
    the engine's edges at `t_ns` as arrays (`edges`: as EdgeViews with their ages, built
    when first read); ale_history: (t_ns, ale) pairs.
    """

    t_ns: int
    estimate: Estimate
    score: Scored | None
    config: EngineConfig
    iterations_per_tick: int
    chunk_iterations: int | None
    counters: Counters
    edge_table: EdgeTable
    robot_ids: tuple[int, ...]
    uav_ids: tuple[int, ...]
    iterations: int
    residual_m: float
    divergences: int
    ale_history: tuple[tuple[int, float], ...]
    ingest: IngestReport | None
    # the robust loss's weight of each measured edge (ids a < b; empty for a plain loss)
    edge_weights: Mapping[tuple[int, int], float] = field(default_factory=dict)

    @property
    def edges(self) -> tuple[EdgeView, ...]:
        return self.edge_table.views

    @property
    def vehicles(self) -> tuple[VehicleReport, ...]:
        return () if self.ingest is None else self.ingest.vehicles


def control_config(
    config: EngineConfig,
    iterations_per_tick: int,
    chunk_iterations: int | None,
    robots_on_range: bool = False,
) -> dict[str, Any]:
    """The engine config as recorded in a Control, with the session's settings (those that
    older recordings lack are written only when they differ from what those did)."""
    out = {**engine_dict(config), "iterations_per_tick": iterations_per_tick}
    if chunk_iterations is not None:
        out["chunk_iterations"] = chunk_iterations
    if robots_on_range:
        out["robots_on_range"] = True
    return out


class Session:
    """Ingest -> engine -> (recorder, subscribers), with the latest state for the API.

    chunk_iterations: a tick's iterations run in solves of this many, so that a tick over
    its budget can stop between them (None: one solve per tick, as older recordings).
    views: refresh `view` after every tick and control (off for a run nobody watches: a
    replay or a synthetic session; their `view` is the one at construction).
    robots_on_range: a vehicle becomes a robot of the engine when it first ranges, not on
    its HEARTBEAT alone (False, as older recordings: a silent vehicle sat at its random start
    as a confident-looking estimate).
    """

    def __init__(
        self,
        engine: Localizer,
        ingest: IngestLike | None = None,
        recorder: RecorderLike | None = None,
        iterations_per_tick: int = 20,
        history: int = 600,
        chunk_iterations: int | None = DEFAULT_CHUNK_ITERATIONS,
        views: bool = True,
    ) -> None:
        self.engine = engine
        self.ingest = ingest
        self.recorder = recorder
        self.iterations_per_tick = check_iterations(iterations_per_tick)
        self.chunk_iterations = chunk_iterations
        self.views = views
        self.robots_on_range = True
        self.kinds: dict[int, bool] = {}  # is_uav of every vehicle seen, robot or not yet
        self.counters = Counters()
        self.truth = TruthTrack()  # scores the estimates; the engine never sees it
        self.scorer = Scorer(self.truth)
        self.latest: Estimate | None = None
        self.latest_score: Scored | None = None
        self.ale_history: deque[tuple[int, float]] = deque(maxlen=history)
        self.subscribers: list[Callable[[Estimate, Scored | None], None]] = []
        self.taps: list[Callable[[bytes, str], None]] = []
        self.listeners: list[Callable[[Event], None]] = []  # decoded events, as recorded
        self.epoch = 0  # bumped when the estimate's frame must jump (start, reset, method)
        self._reports: tuple[int, IngestReport | None] | None = None
        self._stream_links: dict[str, bool] = {}
        self._columns: list[RangeColumns] = []  # received, not yet landed in the engine
        self._columns_n = 0
        self.view = self.snapshot(0)

    # -- inputs ---------------------------------------------------------------------------
    def on_data(self, data: bytes, t_ns: int, link: str, peer: Hashable = None) -> None:
        """Bytes as received on `link` at `t_ns` (a datagram, or a chunk of a stream)."""
        if self.ingest is None:
            raise ConfigError("this session has no MAVLink ingest")
        stream = self._stream_links.get(link)
        if stream is None:  # parsed once per link name, not per datagram
            stream = self._stream_links[link] = is_stream_link(link)
        decoded = (self.ingest.feed_stream if stream else self.ingest.feed)(data, t_ns, link, peer)
        # Only what holds a valid frame is recorded (junk must not fill the disk): a datagram
        # whole, a stream's complete frames. Replay decodes them to the same events.
        kept = decoded.frame_bytes if stream else data if decoded.valid_frames else b""
        if self.recorder is not None and kept:
            self.recorder.raw_frame(t_ns, link, kept)
        if kept:
            for tap in self.taps:  # e.g. --forward: what a vehicle sent, to other stations
                tap(kept, link)
        self.counters.frames += 1
        self.counters.bytes += len(data)
        self._land(decoded.parts, checked=True)

    def on_datagrams(self, frames: Sequence[RawFrame]) -> None:
        """What `on_data` of each in turn does, the datagrams decoded together
        (`Ingest.feed_batch`: array passes); a stream link's chunks go one by one."""
        if self.ingest is None:
            raise ConfigError("this session has no MAVLink ingest")
        streams = self._stream_links
        for f in frames:
            if streams.get(f.link) is not False:
                if f.link not in streams:
                    streams[f.link] = is_stream_link(f.link)
                if streams[f.link]:  # a stream in the batch: every frame as it came
                    for g in frames:
                        self.on_data(g.data, g.t_ns, g.link, g.peer)
                    return
        datas = [f.data for f in frames]
        decoded = self.ingest.feed_batch(
            datas,
            [f.t_ns for f in frames],
            [f.link for f in frames],
            [f.peer for f in frames],
            joined=self.recorder is None,  # a recorder keeps each datagram's ranges with it
        )
        recorder, taps, counters, land = self.recorder, self.taps, self.counters, self._land
        for f, data, dec in zip(frames, datas, decoded, strict=True):
            if dec.valid_frames:  # a datagram is recorded whole, as on_data does
                if recorder is not None:
                    recorder.raw_frame(f.t_ns, f.link, data)
                for tap in taps:
                    tap(data, f.link)
            counters.frames += 1
            counters.bytes += len(data)
            if dec.parts:
                land(dec.parts, checked=True)

    def on_events(self, events: Sequence[Event | RangeColumns]) -> None:
        """Decoded events in order, as `on_event` one by one would do, with each run of
        range reports handed to the engine in one `add_ranges` (columns as they are).
        Unusable reports are refused and counted in `counters.rejected`."""
        self._land(events, checked=False)

    def _land(self, events: Sequence[Event | RangeColumns], checked: bool) -> None:
        """checked: the ingest refused (and counted) the unusable range reports among
        `events` already; each report is checked once on its way (issue 15)."""
        ranges: list[RangeReport] = []
        engine = self.engine
        knows, kinds = engine.knows, self.kinds
        known: set[int] = set()  # robots the engine was seen to know in this call
        rejected, listeners = self.counters.rejected, self.listeners
        for ev in events:
            if ev.__class__ is not RangeReport:
                if ranges:
                    engine.add_ranges(ranges, checked=True)
                    ranges = []
                if isinstance(ev, RangeColumns):
                    self._on_columns(ev)
                else:
                    self.on_event(ev)  # a vehicle or a truth sample: the engine forgets no robot
                continue
            if self._columns:
                self.land()
            if self.recorder is not None:
                self.recorder.event(ev)
            for fn in listeners:
                fn(ev)
            if not checked and (why := ev.problem()) is not None:
                rejected[why] += 1
                continue
            if self.robots_on_range:
                for rid in (ev.source_id, ev.target_id):
                    if rid not in known:
                        if not knows(rid):
                            engine.add_robot(rid, is_uav=kinds.get(rid, False))
                        known.add(rid)
            ranges.append(ev)
            self.counters.ranges += 1
        if ranges:
            engine.add_ranges(ranges, checked=True)

    def _on_columns(self, cols: RangeColumns) -> None:
        """Many range reports at once: recorded as one now, checked and landed in the engine
        with the columns that follow them (`land`), in array passes."""
        if self.recorder is not None:
            self.recorder.event(cols)
        if self.listeners:  # e.g. the live Foxglove scene's graph lines: reports, one by one
            for r in cols.reports():
                for fn in self.listeners:
                    fn(r)
        self._columns.append(cols)
        self._columns_n += len(cols)
        if self._columns_n >= LAND_COLUMNS_AT:
            self.land()

    def land(self) -> None:
        """Hand the columns received since the last call to the engine, as one batch: what
        landing each on arrival would do (robots in order of first appearance, each report
        its edge's latest in arrival order), once for a tick's worth of datagrams. Called
        before anything that reads or changes the engine (a tick, a control, a vehicle or a
        lone report, a snapshot): the engine never sees the order differently."""
        if not self._columns:
            return
        parts, self._columns, self._columns_n = self._columns, [], 0
        if len(parts) == 1:
            cols = parts[0]
        else:
            t, a, b, z, sd = (np.concatenate([getattr(c, f) for c in parts]) for f in _COLUMNS)
            cols = RangeColumns(t, a, b, z, sd)
        bad = cols.problems()
        if bad.any():
            for r in cols.take(bad).reports():
                self.counters.rejected[r.problem() or "bad"] += 1
            cols = cols.take(~bad)
        engine = self.engine
        if self.robots_on_range:
            src, dst = cols.source_id.tolist(), cols.target_id.tolist()
            if engine.unknown(src + dst):
                kinds = self.kinds
                for pair in zip(src, dst, strict=True):  # first appearances, in order
                    for rid in pair:
                        if not engine.knows(rid):
                            engine.add_robot(rid, is_uav=kinds.get(rid, False))
        engine.add_range_columns(cols, checked=True)
        self.counters.ranges += len(cols)

    def forget_unlanded(self) -> None:
        """Drop the columns not yet landed (a replay rewound to its start: a fresh engine)."""
        self._columns, self._columns_n = [], 0

    def on_event(self, ev: Event) -> None:
        """A decoded event. Truth goes to scoring only; the engine never sees it."""
        if self._columns and not isinstance(ev, TruthSample):
            self.land()
        if self.recorder is not None:
            self.recorder.event(ev)
        for fn in self.listeners:
            fn(ev)
        if isinstance(ev, RangeReport):
            why = ev.problem()
            if why is not None:
                self.counters.rejected[why] += 1
                return
            if self.robots_on_range:
                for rid in (ev.source_id, ev.target_id):
                    if not self.engine.knows(rid):
                        self.engine.add_robot(rid, is_uav=self.kinds.get(rid, False))
            self.engine.add_ranges((ev,), checked=True)
            self.counters.ranges += 1
        elif isinstance(ev, VehicleSeen):
            self.kinds[ev.robot_id] = ev.is_uav
            if not self.robots_on_range or self.engine.knows(ev.robot_id):
                self.engine.add_robot(ev.robot_id, is_uav=ev.is_uav)
            self.counters.vehicles_seen += 1
        elif isinstance(ev, TruthSample):
            self.truth.add(ev)
            self.counters.truth_samples += 1

    def tick(
        self, t_ns: int, iterations: int | None = None, budget_s: float | None = None
    ) -> Estimate:
        """Run the engine for one tick (cut short between chunks past `budget_s`), record
        the iterations it ran, and publish its estimate."""
        k = self.iterations_per_tick if iterations is None else iterations
        self.land()
        est, done = self.engine.run_tick(k, t_ns, self.chunk_iterations, budget_s)
        if done < k and est.n_edges > 0:
            self.counters.cut_ticks += 1
        if self.recorder is not None:
            self.recorder.tick(t_ns, done)
        self.counters.ticks += 1
        score = self.latest_score
        if self.scorer.due(est, score):  # else the latest score stands (its tick says which)
            score = self.scorer(est)
            if score is not None:
                self.ale_history.append((t_ns, score.ale))
        self.latest, self.latest_score = est, score
        if self.recorder is not None:
            self.recorder.estimate(est, est.std_m)
        if self.views:
            self.view = self.snapshot(t_ns)
        for fn in list(self.subscribers):
            fn(est, score)
        return est

    def control(self, ev: Control) -> None:
        """Apply an operator action (recorded first). "start": a new session with
        ev.config; "reconfigure": method or gains change; "reset": forget robots and edges."""
        if ev.action not in ("start", "reconfigure", "reset"):
            raise ConfigError(f"unknown control action {ev.action!r}")
        self.land()
        cfg = engine_config_from_dict(ev.config) if ev.action != "reset" else self.engine.config
        ipt = ev.config.get("iterations_per_tick")
        if ipt is not None:
            ipt = check_iterations(int(ipt))
        if ev.action == "start":  # absent keys: as recordings made before they existed
            chunk = ev.config.get("chunk_iterations")
            self.chunk_iterations = None if chunk is None else int(chunk)
            self.robots_on_range = bool(ev.config.get("robots_on_range", False))
        if ipt is not None:
            self.iterations_per_tick = ipt
        if self.recorder is not None:
            self.recorder.control(ev.t_ns, ev.action, self.control_config(cfg))
        if ev.action in ("start", "reset") or cfg.method != self.engine.config.method:
            self.epoch += 1
        self.engine.reconfigure(cfg)
        if ev.action in ("start", "reset"):
            self.engine.reset()
            self.ale_history.clear()
            self.latest = self.latest_score = None
        if ev.action == "start":
            self.counters = Counters()
            self.truth.clear()
            self.kinds.clear()
        if self.views:
            self.view = self.snapshot(ev.t_ns)

    def control_config(self, config: EngineConfig | None = None) -> dict[str, Any]:
        return control_config(
            config or self.engine.config,
            self.iterations_per_tick,
            self.chunk_iterations,
            self.robots_on_range,
        )

    def start_control(self, t_ns: int) -> Control:
        """The Control that starts a session like this one (the head of a recording)."""
        return Control(t_ns, "start", self.control_config())

    # -- views ------------------------------------------------------------------------------
    def altitudes_m(self, robot_ids: Iterable[int]) -> dict[int, float]:
        """The altitude each of robot_ids reports (those that report one), m."""
        if self.ingest is None:
            return {}
        alt = self.ingest.altitude_m
        return {r: a for r in robot_ids if (a := alt(r)) is not None}

    def report(self, now_ns: int) -> IngestReport | None:
        """What the bridge counted (vehicles, links, rejects), None without an ingest."""
        return self.ingest.stats(now_ns) if self.ingest is not None else None

    def snapshot(self, now_ns: int) -> SessionView:
        """The state the API shows, copied (taken on the thread that drives the session).
        The link reports are refreshed at most every REPORTS_EVERY_NS of session time:
        they change on a scale of seconds, and building them costs more than a tick."""
        self.land()
        eng = self.engine
        r = self._reports
        if r is None or not 0 <= now_ns - r[0] < REPORTS_EVERY_NS:
            r = self._reports = (now_ns, self.report(now_ns))
        return SessionView(
            t_ns=now_ns,
            estimate=self.latest or eng.estimate(now_ns),
            score=self.latest_score,
            config=eng.config,
            iterations_per_tick=self.iterations_per_tick,
            chunk_iterations=self.chunk_iterations,
            counters=replace(self.counters, rejected=Counter(self.counters.rejected)),
            edge_table=eng.edge_table(now_ns),
            robot_ids=eng.robot_ids,
            uav_ids=eng.uav_ids,
            iterations=eng.iterations,
            residual_m=eng.residual_m,
            divergences=eng.divergences,
            ale_history=tuple(self.ale_history),
            ingest=r[1],
            edge_weights=eng.edge_weights(),
        )

    def metadata(self) -> dict[str, dict[str, Any]]:
        return {
            # kernel: which step ran ("fused" or "numpy"): the same bits either way
            "software": {"name": "dcl-gcs", "version": __version__, "kernel": kernel_name()},
            "engine": self.control_config(),
        }


def session_for(config: Mapping[str, Any], **kwargs: Any) -> Session:
    """A session whose engine is the one `config` (a recorded Control config) describes."""
    return Session(Localizer(engine_config_from_dict(config)), **kwargs)
