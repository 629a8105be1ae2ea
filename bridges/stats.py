"""Link statistics as ground-station users expect them (MAVProxy's `link` report).

Per vehicle and per (vehicle, link): packets, lost (from each sender's sequence gaps),
loss %, rate, last seen, CRC errors, unknown messages, rejected values, signing results.
Everything is computed from the receive times the caller passes, never the wall clock.
Counters are mutable and stay inside bridges/; what leaves is a frozen report
(`VehicleReport`, `LinkReport`, `IngestReport`), each with `as_dict()` for JSON and recordings.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any

NS = 1_000_000_000
RATE_WINDOW_S = 5


@dataclass(slots=True)
class RateCounter:
    """Packets per whole second over the last RATE_WINDOW_S seconds of receive time."""

    buckets: deque[list[int]] = field(default_factory=lambda: deque(maxlen=RATE_WINDOW_S + 1))

    def hit(self, t_ns: int) -> None:
        self.hit_many(t_ns, 1)

    def hit_many(self, t_ns: int, n: int) -> None:
        """`hit(t_ns)` n times."""
        sec = t_ns // NS
        b = self.buckets
        if b and b[-1][0] == sec:
            b[-1][1] += n
        else:
            b.append([sec, n])

    def rate_hz(self, now_ns: int, first_ns: int) -> float:
        now_s = now_ns // NS
        lo = now_s - RATE_WINDOW_S
        n = sum(c for s, c in self.buckets if lo < s <= now_s)
        span = min(RATE_WINDOW_S, max(1, now_s - first_ns // NS + 1))
        return n / span


def loss_pct(packets: int, lost: int) -> float:
    total = packets + lost
    return round(100.0 * lost / total, 3) if total else 0.0


@dataclass(slots=True)
class SeqCounter:
    """Lost packets of one sender on one link, from its 8-bit sequence numbers (per component)."""

    packets: int = 0
    lost: int = 0
    out_of_order: int = 0
    last_seq: dict[int, int] = field(default_factory=dict)

    def see(self, component_id: int, seq: int) -> int:
        """Count one packet; returns how many were lost just before it."""
        self.packets += 1
        last = self.last_seq.get(component_id)
        gap = 0 if last is None else (seq - last - 1) & 0xFF
        if gap >= 128:  # a duplicate or a late packet, not ~200 lost ones
            self.out_of_order += 1
            return 0
        self.last_seq[component_id] = seq
        self.lost += gap
        return gap


@dataclass(slots=True)
class VehicleStats:
    system_id: int
    is_vehicle: bool = False
    is_uav: bool = False
    mav_type: int | None = None
    sent_truth: bool = False
    packets: int = 0
    lost: int = 0
    ranges: int = 0
    crc_errors: int = 0
    unknown_messages: int = 0
    signing_accepted: int = 0
    signing_rejected: int = 0
    rejected: Counter[str] = field(default_factory=Counter)
    first_ns: int = -1
    last_ns: int = -1
    altitude_m: float | None = None
    rate: RateCounter = field(default_factory=RateCounter)
    per_link: dict[str, SeqCounter] = field(default_factory=dict)

    last_link: str = ""
    last_peer: Hashable = None

    def report(self, now_ns: int, down_after_s: float) -> VehicleReport:
        heard = self.last_ns >= 0
        age_s = (now_ns - self.last_ns) / NS if heard else None
        return VehicleReport(
            system_id=self.system_id,
            is_uav=self.is_uav,
            mav_type=self.mav_type,
            up=heard and age_s is not None and age_s <= down_after_s,
            packets=self.packets,
            lost=self.lost,
            loss_pct=loss_pct(self.packets, self.lost),
            out_of_order=sum(s.out_of_order for s in self.per_link.values()),
            rate_hz=round(self.rate.rate_hz(now_ns, self.first_ns), 3) if heard else 0.0,
            last_seen_s=None if age_s is None else round(age_s, 6),
            ranges=self.ranges,
            has_ranged=self.ranges > 0,
            altitude_m=self.altitude_m,
            crc_errors=self.crc_errors,
            unknown_messages=self.unknown_messages,
            rejected=dict(sorted(self.rejected.items())),
            signing_accepted=self.signing_accepted,
            signing_rejected=self.signing_rejected,
            link=self.last_link,
            links={
                name: LinkShare(s.packets, s.lost, loss_pct(s.packets, s.lost))
                for name, s in sorted(self.per_link.items())
            },
        )


@dataclass(slots=True)
class LinkStats:
    name: str
    datagrams: int = 0
    bytes: int = 0
    packets: int = 0
    lost: int = 0
    noise_bytes: int = 0
    crc_errors: int = 0
    unknown_messages: int = 0
    signing_accepted: int = 0
    signing_rejected: int = 0
    rejected: Counter[str] = field(default_factory=Counter)
    first_ns: int = -1
    last_ns: int = -1
    rate: RateCounter = field(default_factory=RateCounter)

    unrecorded_datagrams: int = 0
    unrecorded_bytes: int = 0
    cut_short: int = 0

    def report(self, now_ns: int, down_after_s: float) -> LinkReport:
        heard = self.last_ns >= 0
        age_s = (now_ns - self.last_ns) / NS if heard else None
        return LinkReport(
            name=self.name,
            up=heard and age_s is not None and age_s <= down_after_s,
            reads=self.datagrams,
            bytes=self.bytes,
            packets=self.packets,
            lost=self.lost,
            loss_pct=loss_pct(self.packets, self.lost),
            rate_hz=round(self.rate.rate_hz(now_ns, self.first_ns), 3) if heard else 0.0,
            last_seen_s=None if age_s is None else round(age_s, 6),
            noise_bytes=self.noise_bytes,
            crc_errors=self.crc_errors,
            unknown_messages=self.unknown_messages,
            unrecorded_datagrams=self.unrecorded_datagrams,
            unrecorded_bytes=self.unrecorded_bytes,
            cut_short=self.cut_short,
            signing_accepted=self.signing_accepted,
            signing_rejected=self.signing_rejected,
            rejected=dict(sorted(self.rejected.items())),
        )


# -- what leaves bridges/ -------------------------------------------------------------------


@dataclass(frozen=True)
class LinkShare:
    """One vehicle's traffic on one link."""

    packets: int
    lost: int
    loss_pct: float

    def as_dict(self) -> dict[str, Any]:
        return {"packets": self.packets, "lost": self.lost, "loss_pct": self.loss_pct}


@dataclass(frozen=True)
class VehicleReport:
    """One sender as a ground station shows it. has_ranged: it sent at least one valid range
    (a HEARTBEAT-only vehicle is seen, not localized). link: the link it was last heard on."""

    system_id: int
    is_uav: bool
    mav_type: int | None
    up: bool
    packets: int
    lost: int
    loss_pct: float
    out_of_order: int
    rate_hz: float
    last_seen_s: float | None
    ranges: int
    has_ranged: bool
    altitude_m: float | None
    crc_errors: int
    unknown_messages: int
    rejected: Mapping[str, int]
    signing_accepted: int
    signing_rejected: int
    link: str
    links: Mapping[str, LinkShare]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (the keys of the former stats dict, plus has_ranged and link)."""
        return {
            "system_id": self.system_id,
            "is_uav": self.is_uav,
            "mav_type": self.mav_type,
            "up": self.up,
            "packets": self.packets,
            "lost": self.lost,
            "loss_pct": self.loss_pct,
            "out_of_order": self.out_of_order,
            "rate_hz": self.rate_hz,
            "last_seen_s": self.last_seen_s,
            "ranges": self.ranges,
            "has_ranged": self.has_ranged,
            "altitude_m": self.altitude_m,
            "crc_errors": self.crc_errors,
            "unknown_messages": self.unknown_messages,
            "rejected": dict(self.rejected),
            "signing_accepted": self.signing_accepted,
            "signing_rejected": self.signing_rejected,
            "link": self.link,
            "links": {k: v.as_dict() for k, v in self.links.items()},
        }


@dataclass(frozen=True)
class LinkReport:
    """One link: what it read, what was valid, what was thrown away and why.

    unrecorded_*: datagrams (stream chunks) that held no accepted frame, so a recorder keeps
    none of their bytes. cut_short: reads whose scan hit the failed-candidate budget.
    dropped_*: frames the link could not send (a full TCP or UDP write buffer)."""

    name: str
    up: bool
    reads: int
    bytes: int
    packets: int
    lost: int
    loss_pct: float
    rate_hz: float
    last_seen_s: float | None
    noise_bytes: int
    crc_errors: int
    unknown_messages: int
    unrecorded_datagrams: int
    unrecorded_bytes: int
    cut_short: int
    signing_accepted: int
    signing_rejected: int
    rejected: Mapping[str, int]
    dropped_frames: int = 0
    dropped_bytes: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "up": self.up,
            "reads": self.reads,
            "bytes": self.bytes,
            "packets": self.packets,
            "lost": self.lost,
            "loss_pct": self.loss_pct,
            "rate_hz": self.rate_hz,
            "last_seen_s": self.last_seen_s,
            "noise_bytes": self.noise_bytes,
            "crc_errors": self.crc_errors,
            "unknown_messages": self.unknown_messages,
            "unrecorded_datagrams": self.unrecorded_datagrams,
            "unrecorded_bytes": self.unrecorded_bytes,
            "cut_short": self.cut_short,
            "signing_accepted": self.signing_accepted,
            "signing_rejected": self.signing_rejected,
            "rejected": dict(self.rejected),
            "dropped_frames": self.dropped_frames,
            "dropped_bytes": self.dropped_bytes,
        }


@dataclass(frozen=True)
class IngestReport:
    """Everything Ingest counted at one receive time.

    vehicles: senders that are vehicles; truth_sources: senders of ground truth only.
    rejected: frames and bytes refused, by kind; unused: valid frames of known message types
    the bridge does not use, by type name; routes: vehicles the downlink can reach now;
    unrecorded_* and cut_short: the links' totals (see LinkReport)."""

    vehicles: tuple[VehicleReport, ...]
    vehicles_up: int
    truth_sources: tuple[VehicleReport, ...]
    links: tuple[LinkReport, ...]
    rejected: Mapping[str, int]
    unused: Mapping[str, int]
    packets: int
    lost: int
    signing: bool
    routes: int
    unrecorded_datagrams: int
    unrecorded_bytes: int
    cut_short: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (the keys of the former stats dict, plus unused and routes)."""
        return {
            "vehicles": [v.as_dict() for v in self.vehicles],
            "vehicles_up": self.vehicles_up,
            "truth_sources": [v.as_dict() for v in self.truth_sources],
            "links": [ls.as_dict() for ls in self.links],
            "rejected": dict(self.rejected),
            "unused": dict(self.unused),
            "packets": self.packets,
            "lost": self.lost,
            "signing": self.signing,
            "routes": self.routes,
            "unrecorded_datagrams": self.unrecorded_datagrams,
            "unrecorded_bytes": self.unrecorded_bytes,
            "cut_short": self.cut_short,
        }
