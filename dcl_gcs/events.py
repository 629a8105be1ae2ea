"""Domain values that travel between the rooms: what the bridge reports, what the engine says."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dcl_gcs.errors import ConfigError

MAX_RANGE_M = 10_000.0


@dataclass(frozen=True)
class RangeReport:
    """One range measured by `source_id` to `target_id` (robot ids: a vehicle's MAVLink
    system id, or a gateway's 32-bit node id; see `bridges.ingest.robot_id`).

    t_ns: receive time (ns, the clock of whoever feeds the engine); std_m: 1-sigma.
    """

    t_ns: int
    source_id: int
    target_id: int
    range_m: float
    std_m: float = 0.0
    link: str = ""

    def problem(self) -> str | None:
        """Why this report is unusable, or None if it is fine."""
        if self.source_id == self.target_id:
            return "self_range"
        if not math.isfinite(self.range_m):
            return "non_finite"
        if self.range_m < 0:
            return "negative"
        if self.range_m > MAX_RANGE_M:
            return "absurd"
        if not (math.isfinite(self.std_m) and self.std_m >= 0):
            return "bad_std"
        return None


@dataclass(frozen=True)
class VehicleSeen:
    """A vehicle announced itself (MAVLink HEARTBEAT); is_uav from its HEARTBEAT type."""

    t_ns: int
    robot_id: int
    is_uav: bool
    link: str = ""


@dataclass(frozen=True)
class TruthSample:
    """Ground truth of one robot from a source that knows it (the emulator's marked stream).

    Used only to score estimates; the engine never sees it.
    """

    t_ns: int
    robot_id: int
    x_m: float
    y_m: float


@dataclass(frozen=True, eq=False)
class RangeColumns:
    """Many range reports as columns (a gateway datagram's batches), in arrival order: what
    `RangeReport`s with these values would be, without an object per range.

    t_ns, source_id, target_id: (k,) int64; range_m, std_m: (k,) float64; link: one for all.
    """

    t_ns: np.ndarray
    source_id: np.ndarray
    target_id: np.ndarray
    range_m: np.ndarray
    std_m: np.ndarray
    link: str = ""

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def problems(self) -> np.ndarray:
        """(k,) bool: the reports `RangeReport.problem` would refuse."""
        z, std = self.range_m, self.std_m
        return (
            (self.source_id == self.target_id)
            | ~np.isfinite(z)
            | (z < 0)
            | (z > MAX_RANGE_M)
            | ~(np.isfinite(std) & (std >= 0))
        )

    def reports(self) -> list[RangeReport]:
        """The same values as RangeReports (Python ints and floats)."""
        link = self.link
        return [
            RangeReport(t, a, b, z, s, link)
            for t, a, b, z, s in zip(
                self.t_ns.tolist(),
                self.source_id.tolist(),
                self.target_id.tolist(),
                self.range_m.tolist(),
                self.std_m.tolist(),
                strict=True,
            )
        ]

    def take(self, keep: np.ndarray) -> RangeColumns:
        """The reports where keep ((k,) bool or indices) selects."""
        return RangeColumns(
            self.t_ns[keep],
            self.source_id[keep],
            self.target_id[keep],
            self.range_m[keep],
            self.std_m[keep],
            self.link,
        )


Event = RangeReport | VehicleSeen | TruthSample


@dataclass(frozen=True)
class RawFrame:
    """Bytes as received on `link` at `t_ns` (a datagram, or a chunk of a stream)."""

    t_ns: int
    link: str
    data: bytes
    peer: object = field(default=None, compare=False)


@dataclass(frozen=True)
class Tick:
    """Run the engine at `t_ns`.

    iterations: how many (None: the session's iterations per tick); budget_s: wall time
    the tick may take before it is cut short between chunks (None: no limit; live only,
    the iterations actually run are what gets recorded).
    """

    t_ns: int
    iterations: int | None = None
    budget_s: float | None = None


@dataclass(frozen=True)
class Control:
    """An operator action on the engine and the engine config after it.

    action: "start" (a new session: the engine restarts with `config`), "reconfigure"
    (method or gains change, estimates kept) or "reset" (forget robots and edges).
    config: the engine config as a plain mapping (see `engine_config_from_dict`), with the
    session's `iterations_per_tick` and `chunk_iterations`.
    """

    t_ns: int
    action: str
    config: dict[str, Any] = field(default_factory=dict, hash=False)


SessionEvent = Event | RawFrame | Tick | Control


@dataclass(frozen=True)
class Estimate:
    """The engine's estimate after a tick.

    robot_ids: (n,) ids in the engine's node order; position_m: (n, 2) in the swarm's frame.
    newest_report_ns: receive time of the newest range the tick used (-1 if none).
    status: (n,) each robot's `dcl_gcs.localizability` status (localized, ambiguous,
    unlocalizable, split, uncertain), empty if not assessed.
    std_m: (n,) each robot's position std (m, sqrt of its covariance's trace, from the
    gauge-fixed Fisher information; inf where the ranges do not bound it), None if not
    assessed.
    """

    t_ns: int
    tick: int
    method: str
    robot_ids: tuple[int, ...]
    position_m: np.ndarray
    iterations: int
    residual_m: float
    n_edges: int
    newest_report_ns: int = -1
    uav_ids: tuple[int, ...] = field(default=())
    status: tuple[str, ...] = field(default=())
    std_m: np.ndarray | None = None

    def as_dict(self) -> dict[int, tuple[float, float]]:
        return {
            rid: (float(x), float(y))
            for rid, (x, y) in zip(self.robot_ids, self.position_m, strict=True)
        }


def horizontal_range(
    slant_m: float, dh_m: float, slant_std_m: float, dh_std_m: float = 0.0
) -> tuple[float, float]:
    """Project a slant range onto the plane: sqrt(z^2 - dh^2), with first-order uncertainty.

    sigma_h^2 = (z/h)^2 sigma_z^2 + (dh/h)^2 sigma_dh^2. When |dh| > z (noise), the pair is
    taken as vertically stacked: horizontal range 0 with the slant's uncertainty.
    """
    if not (math.isfinite(slant_m) and math.isfinite(dh_m)):
        raise ConfigError("slant range and height difference must be finite")
    h2 = slant_m * slant_m - dh_m * dh_m
    if h2 <= 0.0:
        return 0.0, max(slant_std_m, dh_std_m)
    h = math.sqrt(h2)
    var = (slant_m / h) ** 2 * slant_std_m**2 + (dh_m / h) ** 2 * dh_std_m**2
    return h, math.sqrt(var)
