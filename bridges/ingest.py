"""Ingest: MAVLink bytes in, the domain's events out (RangeReport, VehicleSeen, TruthSample).

Each UDP datagram is scanned on its own (`feed`); TCP and serial keep one pending tail per
link (`feed_stream`). Bad input (noise, bad CRC, unknown ids, unusable values, failed
signatures) is counted by kind in `stats()` and never reaches the engine. Deterministic: the
same bytes with the same receive times give the same events and the same stats.

Slant ranges become horizontal ranges here, with the latest altitude each vehicle reported
(ALTITUDE.altitude_relative, -LOCAL_POSITION_NED.z or GLOBAL_POSITION_INT.relative_alt);
a vehicle that never reported one is taken to be on the ground (0 m).
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

from bridges.codec import (
    Decoder,
    Frame,
    ScanCounts,
    non_vehicle_types,
    scan,
    signature_fields,
    signature_ok,
    uav_types,
)
from bridges.errors import SigningError
from bridges.stats import LinkStats, SeqCounter, VehicleStats
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Event, RangeReport, TruthSample, VehicleSeen, horizontal_range

log = logging.getLogger(__name__)

# a new signing stream may start at most one minute behind the newest accepted timestamp
NEW_STREAM_SLACK = 60 * 100_000

_HEARTBEAT = Decoder("HEARTBEAT", ("type",))
_RANGE = Decoder("DCL_RANGE", ("distance", "distance_std", "target_system"))
_TRUTH = Decoder("DCL_GROUND_TRUTH", ("robot_system", "x", "y"))
_ALTITUDE = Decoder("ALTITUDE", ("altitude_relative",))
_LOCAL_NED = Decoder("LOCAL_POSITION_NED", ("z",))
_GLOBAL_INT = Decoder("GLOBAL_POSITION_INT", ("relative_alt",))


@dataclass(frozen=True)
class IngestConfig:
    """signing_key: 32 bytes; when set, unsigned, wrongly signed and replayed frames are
    rejected. down_after_s: a vehicle or link is down after this much silence.
    altitude_std_m: 1-sigma of each reported altitude (enters the horizontal range's std)."""

    signing_key: bytes | None = None
    down_after_s: float = 5.0
    altitude_std_m: float = 0.0

    def __post_init__(self) -> None:
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise SigningError(f"a signing key is 32 bytes, got {len(self.signing_key)}")
        if not (self.down_after_s > 0 and math.isfinite(self.down_after_s)):
            raise ConfigError(
                f"down_after_s must be a positive number of seconds, got {self.down_after_s}"
            )


class Ingest:
    """Turns MAVLink bytes from any number of links into domain events, with statistics."""

    def __init__(self, config: IngestConfig | None = None) -> None:
        self.config = config or IngestConfig()
        self._uav_types = uav_types()
        self._non_vehicle = non_vehicle_types()
        self._vehicles: dict[int, VehicleStats] = {}
        self._links: dict[str, LinkStats] = {}
        self._rejected: Counter[str] = Counter()
        self._pending: dict[str, bytes] = {}
        self._streams: dict[tuple[int, int, int], int] = {}
        self._sign_newest = 0
        self._dh_std_m = 2.0**0.5 * self.config.altitude_std_m
        self._down_ns = int(self.config.down_after_s * 1e9)

    # -- input ------------------------------------------------------------------------------
    def feed(self, data: bytes, t_ns: int, link: str) -> list[Event]:
        """Events in one UDP datagram (scanned with fresh parser state). Never raises."""
        return self._guarded(bytes(data), t_ns, link, final=True)

    def feed_stream(self, data: bytes, t_ns: int, link: str) -> list[Event]:
        """Events completed by the next chunk of a byte stream (TCP, serial). Never raises."""
        return self._guarded(self._pending.pop(link, b"") + bytes(data), t_ns, link, final=False)

    def _guarded(self, data: bytes, t_ns: int, link: str, final: bool) -> list[Event]:
        try:
            return self._ingest(data, t_ns, link, final)
        except Exception:  # the bridge must survive anything a link throws at it
            log.exception("ingest failed on %d bytes from %s", len(data), link)
            self._rejected["internal_error"] += 1
            return []

    def _ingest(self, data: bytes, t_ns: int, link: str, final: bool) -> list[Event]:
        ls = self._links.get(link)
        if ls is None:
            ls = self._links[link] = LinkStats(link)
        ls.datagrams += 1
        ls.bytes += len(data)
        counts = ScanCounts()
        frames, used = scan(data, counts, final)
        if used < len(data):
            self._pending[link] = data[used:]
        if counts.noise_bytes:
            ls.noise_bytes += counts.noise_bytes
            self._rejected["noise_bytes"] += counts.noise_bytes
        events: list[Event] = []
        for f in frames:
            self._frame(f, t_ns, link, ls, events)
        if counts.bad_crc:
            self._count_bad(ls, counts.bad_crc_ids, "bad_crc")
        if counts.unknown:
            self._count_bad(ls, counts.unknown_ids, "unknown_message")
        return events

    def _count_bad(self, ls: LinkStats, system_ids: list[int], kind: str) -> None:
        self._rejected[kind] += len(system_ids)
        for sid in system_ids:
            if kind == "bad_crc":
                ls.crc_errors += 1
            else:
                ls.unknown_messages += 1
            v = self._vehicles.get(sid)  # a known sender only: noise has random ids
            if v is not None and v.packets:
                if kind == "bad_crc":
                    v.crc_errors += 1
                else:
                    v.unknown_messages += 1

    def _vehicle(self, system_id: int) -> VehicleStats:
        v = self._vehicles.get(system_id)
        if v is None:
            v = self._vehicles[system_id] = VehicleStats(system_id)
        return v

    def _signature_problem(self, f: Frame, key: bytes) -> str | None:
        if not f.signed:
            return "unsigned"
        if not signature_ok(f.raw, key):
            return "bad_signature"
        link_id, ts = signature_fields(f.raw)
        stream = (link_id, f.system_id, f.component_id)
        last = self._streams.get(stream)
        if (last is not None and ts <= last) or (
            last is None and ts + NEW_STREAM_SLACK < self._sign_newest
        ):
            return "replayed"
        self._streams[stream] = ts
        if ts > self._sign_newest:
            self._sign_newest = ts
        return None

    def _frame(self, f: Frame, t_ns: int, link: str, ls: LinkStats, out: list[Event]) -> None:
        v = self._vehicle(f.system_id)
        key = self.config.signing_key
        if key is not None:
            why = self._signature_problem(f, key)
            if why is not None:
                self._rejected[why] += 1
                ls.signing_rejected += 1
                ls.rejected[why] += 1
                v.signing_rejected += 1
                v.rejected[why] += 1
                return
            v.signing_accepted += 1
        seq = v.per_link.get(link)
        if seq is None:
            seq = v.per_link[link] = SeqCounter()
        elif v.last_ns >= 0 and t_ns - v.last_ns > self._down_ns:
            # back after being down: the sequence may have restarted (a reboot) or wrapped any
            # number of times, so the gap says nothing about loss; count afresh from here
            seq.last_seq.clear()
        gap = seq.see(f.component_id, f.seq)
        v.packets += 1
        v.lost += gap
        ls.packets += 1
        ls.lost += gap
        if v.first_ns < 0:
            v.first_ns = t_ns
        if ls.first_ns < 0:
            ls.first_ns = t_ns
        v.last_ns = t_ns
        ls.last_ns = t_ns
        v.rate.hit(t_ns)
        ls.rate.hit(t_ns)
        mid = f.msg_id
        if mid == _RANGE.msg_id:
            self._range(f, v, t_ns, link, ls, out)
        elif mid == _HEARTBEAT.msg_id:
            (mav_type,) = _HEARTBEAT(f.payload)
            if mav_type not in self._non_vehicle:
                v.is_vehicle = True
                v.mav_type = mav_type
                v.is_uav = mav_type in self._uav_types
                out.append(VehicleSeen(t_ns, f.system_id, v.is_uav, link))
        elif mid == _TRUTH.msg_id:
            robot, x, y = _TRUTH(f.payload)
            if math.isfinite(x) and math.isfinite(y):
                v.sent_truth = True
                out.append(TruthSample(t_ns, robot, float(x), float(y)))
            else:
                self._reject(v, ls, "non_finite_truth")
        elif mid == _ALTITUDE.msg_id:
            self._altitude(v, ls, _ALTITUDE(f.payload)[0])
        elif mid == _LOCAL_NED.msg_id:
            self._altitude(v, ls, -_LOCAL_NED(f.payload)[0])
        elif mid == _GLOBAL_INT.msg_id:
            self._altitude(v, ls, _GLOBAL_INT(f.payload)[0] / 1000.0)

    def _reject(self, v: VehicleStats, ls: LinkStats, kind: str) -> None:
        self._rejected[kind] += 1
        v.rejected[kind] += 1
        ls.rejected[kind] += 1

    def _altitude(self, v: VehicleStats, ls: LinkStats, alt_m: float) -> None:
        if math.isfinite(alt_m) and abs(alt_m) < 100_000.0:
            v.altitude_m = float(alt_m)
        else:
            self._reject(v, ls, "bad_altitude")

    def _range(
        self, f: Frame, v: VehicleStats, t_ns: int, link: str, ls: LinkStats, out: list[Event]
    ) -> None:
        dist, std, target = _RANGE(f.payload)
        rep = RangeReport(t_ns, f.system_id, target, dist, std, link)
        why = rep.problem()
        if why is None and target == 0:
            why = "bad_target"
        if why is not None:
            self._reject(v, ls, why)
            return
        v.is_vehicle = True
        v.ranges += 1
        src_alt = v.altitude_m or 0.0
        tgt = self._vehicles.get(target)
        dh = src_alt - ((tgt.altitude_m or 0.0) if tgt is not None else 0.0)
        if dh != 0.0 or self._dh_std_m:
            h_m, h_std = horizontal_range(dist, dh, std, self._dh_std_m)
            rep = RangeReport(t_ns, f.system_id, target, h_m, h_std, link)
        out.append(rep)

    # -- output -----------------------------------------------------------------------------
    def altitude_m(self, system_id: int) -> float | None:
        """The latest altitude `system_id` reported (None if it never did)."""
        v = self._vehicles.get(system_id)
        return None if v is None else v.altitude_m

    def vehicles(self, now_ns: int) -> list[dict[str, Any]]:
        """Every vehicle heard (a vehicle HEARTBEAT or a range), by system id."""
        down = self.config.down_after_s
        return [
            v.report(now_ns, down)
            for sid, v in sorted(self._vehicles.items())
            if v.is_vehicle and v.packets
        ]

    def stats(self, now_ns: int) -> dict[str, Any]:
        """JSON-ready statistics at receive time `now_ns` (vehicles, links, rejected by kind)."""
        down = self.config.down_after_s
        vehicles = self.vehicles(now_ns)
        return {
            "vehicles": vehicles,
            "vehicles_up": sum(1 for v in vehicles if v["up"]),
            "truth_sources": [
                v.report(now_ns, down)
                for _, v in sorted(self._vehicles.items())
                if v.sent_truth and not v.is_vehicle
            ],
            "links": [ls.report(now_ns, down) for _, ls in sorted(self._links.items())],
            "rejected": dict(sorted(self._rejected.items())),
            "packets": sum(ls.packets for ls in self._links.values()),
            "lost": sum(ls.lost for ls in self._links.values()),
            "signing": self.config.signing_key is not None,
        }
