"""The session: one pipeline from received bytes to published estimates.

Live service and replay drive the same `Session` with the same calls: `on_data` (bytes as
received, with their receive time and link), `tick` (run the engine), `reconfigure`/`reset`
(control). Every call that changes state is recorded first, so a recording replays to
bit-identical estimates.
"""

from __future__ import annotations

import logging
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np

from dcl_gcs import __version__
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate, Event, RangeReport, TruthSample, VehicleSeen
from dcl_gcs.metrics import ale, align_rigid, aligned_rmse
from dcl_gcs.solver import SolverConfig

log = logging.getLogger(__name__)

STREAM_SCHEMES = ("tcp", "tcpin", "serial")


def is_stream_link(link: str) -> bool:
    """TCP and serial links carry a byte stream; UDP links carry whole datagrams."""
    scheme = link.split(":", 1)[0]
    return scheme in STREAM_SCHEMES or link.startswith("/dev/")


class IngestLike(Protocol):
    def feed(self, data: bytes, t_ns: int, link: str) -> list[Event]: ...
    def feed_stream(self, data: bytes, t_ns: int, link: str) -> list[Event]: ...
    def stats(self, now_ns: int) -> dict[str, Any]: ...
    def vehicles(self, now_ns: int) -> list[dict[str, Any]]: ...


class RecorderLike(Protocol):
    def raw_frame(self, t_ns: int, link: str, data: bytes) -> None: ...
    def event(self, ev: RangeReport | VehicleSeen | TruthSample) -> None: ...
    def tick(self, t_ns: int, iterations: int) -> None: ...
    def control(self, t_ns: int, action: str, config: dict[str, Any]) -> None: ...
    def estimate(self, est: Estimate) -> None: ...
    def stats(self, t_ns: int, stats: dict[str, Any]) -> None: ...
    def close(self) -> None: ...


def engine_config_to_dict(cfg: EngineConfig) -> dict[str, Any]:
    return asdict(cfg)


def engine_config_from_dict(d: dict[str, Any]) -> EngineConfig:
    solver = SolverConfig.from_dict(d.get("solver", {}))
    rest = {k: v for k, v in d.items() if k != "solver"}
    return EngineConfig(solver=solver, **rest)


@dataclass(frozen=True)
class Scored:
    """Accuracy of one tick's estimate against the truth the source gave (None without)."""

    t_ns: int
    tick: int
    ale: float
    rmse_m: float
    aligned_m: dict[int, tuple[float, float]]
    truth_m: dict[int, tuple[float, float]]


@dataclass
class Counters:
    frames: int = 0
    bytes: int = 0
    ranges: int = 0
    vehicles_seen: int = 0
    truth_samples: int = 0
    ticks: int = 0
    rejected: Counter[str] = field(default_factory=Counter)


class Session:
    """Ingest -> engine -> (recorder, subscribers), with the latest state for the API."""

    def __init__(
        self,
        engine: Localizer,
        ingest: IngestLike | None = None,
        recorder: RecorderLike | None = None,
        iterations_per_tick: int = 20,
        history: int = 600,
    ) -> None:
        if iterations_per_tick < 1:
            raise ConfigError(f"iterations per tick must be >= 1, got {iterations_per_tick}")
        self.engine = engine
        self.ingest = ingest
        self.recorder = recorder
        self.iterations_per_tick = iterations_per_tick
        self.counters = Counters()
        self.truth: dict[int, tuple[float, float]] = {}
        self.latest: Estimate | None = None
        self.latest_score: Scored | None = None
        self.ale_history: deque[tuple[int, float]] = deque(maxlen=history)
        self.subscribers: list[Callable[[Estimate, Scored | None], None]] = []
        self.started_ns = time.time_ns()

    # -- inputs ---------------------------------------------------------------------------
    def on_data(self, data: bytes, t_ns: int, link: str) -> None:
        """Bytes as received on `link` at `t_ns` (a datagram, or a chunk of a stream)."""
        if self.ingest is None:
            raise ConfigError("this session has no MAVLink ingest")
        if self.recorder is not None:
            self.recorder.raw_frame(t_ns, link, data)
        self.counters.frames += 1
        self.counters.bytes += len(data)
        feed = self.ingest.feed_stream if is_stream_link(link) else self.ingest.feed
        for ev in feed(data, t_ns, link):
            self.on_event(ev)

    def on_event(self, ev: Event) -> None:
        """A decoded event. Truth goes to scoring only; the engine never sees it."""
        if self.recorder is not None:
            self.recorder.event(ev)
        if isinstance(ev, RangeReport):
            why = ev.problem()
            if why is not None:
                self.counters.rejected[why] += 1
                return
            self.engine.add_range(ev)
            self.counters.ranges += 1
        elif isinstance(ev, VehicleSeen):
            self.engine.add_robot(ev.robot_id, is_uav=ev.is_uav)
            self.counters.vehicles_seen += 1
        elif isinstance(ev, TruthSample):
            self.truth[ev.robot_id] = (ev.x_m, ev.y_m)
            self.counters.truth_samples += 1

    def tick(self, t_ns: int, iterations: int | None = None) -> Estimate:
        """Run the engine for one tick and publish its estimate."""
        k = self.iterations_per_tick if iterations is None else iterations
        if self.recorder is not None:
            self.recorder.tick(t_ns, k)
        est = self.engine.step(k, t_ns)
        self.counters.ticks += 1
        score = self.score(est)
        self.latest, self.latest_score = est, score
        if score is not None:
            self.ale_history.append((t_ns, score.ale))
        if self.recorder is not None:
            self.recorder.estimate(est)
        for fn in list(self.subscribers):
            fn(est, score)
        return est

    def reconfigure(
        self, t_ns: int, config: EngineConfig, iterations_per_tick: int | None = None
    ) -> None:
        if iterations_per_tick is not None:
            if iterations_per_tick < 1:
                raise ConfigError(f"iterations per tick must be >= 1, got {iterations_per_tick}")
            self.iterations_per_tick = iterations_per_tick
        if self.recorder is not None:
            self.recorder.control(t_ns, "reconfigure", self.control_config(config))
        self.engine.reconfigure(config)

    def reset(self, t_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.control(t_ns, "reset", self.control_config(self.engine.config))
        self.engine.reset()
        self.ale_history.clear()
        self.latest = self.latest_score = None

    def control_config(self, config: EngineConfig) -> dict[str, Any]:
        return {**engine_config_to_dict(config), "iterations_per_tick": self.iterations_per_tick}

    # -- scoring and views ------------------------------------------------------------------
    def score(self, est: Estimate) -> Scored | None:
        """ALE and aligned RMSE over the robots that have both an estimate and a truth."""
        ids = [r for r in est.robot_ids if r in self.truth]
        if len(ids) < 3:
            return None
        index = {r: k for k, r in enumerate(est.robot_ids)}
        e = est.position_m[[index[r] for r in ids]]
        t = np.array([self.truth[r] for r in ids])
        aligned = align_rigid(t, e)
        return Scored(
            t_ns=est.t_ns,
            tick=est.tick,
            ale=ale(t, e),
            rmse_m=aligned_rmse(t, e),
            aligned_m={r: (float(x), float(y)) for r, (x, y) in zip(ids, aligned, strict=True)},
            truth_m={r: self.truth[r] for r in ids},
        )

    def stats(self, now_ns: int) -> dict[str, Any]:
        return self.ingest.stats(now_ns) if self.ingest is not None else {}

    def vehicles(self, now_ns: int) -> list[dict[str, Any]]:
        return self.ingest.vehicles(now_ns) if self.ingest is not None else []

    def metadata(self) -> dict[str, dict[str, str]]:
        return {
            "software": {"name": "dcl-gcs", "version": __version__},
            "engine": {k: str(v) for k, v in self.control_config(self.engine.config).items()},
        }
