"""Ingest: MAVLink bytes in, the domain's events out (RangeReport, VehicleSeen, TruthSample).

Each UDP datagram is scanned on its own (`feed`); TCP and serial keep one pending tail per
(link, peer), so the clients of one `tcpin` link never mix their bytes (`feed_stream`). Both
return a `Decoded`: the events, how many frames were accepted, and (streams) the bytes of
those frames, so a recorder keeps only what holds a frame. Bad input (noise, bad CRC, unknown
ids, unusable values, failed signatures, refused system ids, spoofed truth) is counted by kind
in `stats()` and never reaches the engine; valid frames of message types the bridge does not
use are counted by type name. Deterministic: the same bytes with the same receive times give
the same events and the same stats.

Identity: system ids 0 (broadcast) and 255 (the ground station's own) are refused; ground
truth is accepted only from `IngestConfig.truth_system_id`. The engine's robots are node ids
(`robot_id`, the one place that maps them): a vehicle's own DCL_RANGE is from node = its
system id to node = target_system; a gateway's DCL_RANGE_BATCH carries 32-bit node ids (up to
12 ranges a frame), and its own system id is not a robot. So per-vehicle ranges and gateways
mix: a vehicle that is also a UWB node uses its system id as node id. Node id 0 is refused.
A batched range's time is its receive time minus its stated age (`time_offset_usec`).
A datagram's run of batch frames is decoded in one numpy pass (`bridges.range_batch`) into
one `RangeColumns` part: `Decoded.parts` carries it to the session and the recorder without
an object per range; `Decoded.events` gives the same ranges as RangeReports when asked.
`feed_batch` takes many datagrams at once (a replay's, between two ticks): those that are a
vehicle's plain run of frames (`bridges.frame_batch`) are checked and decoded in array passes
and their stats taken datagram by datagram, with the same events and stats as `feed` of each.

Routes (for the downlink): the (link, peer) each system id's last accepted frame came from;
a route lasts while the vehicle is up (down_after_s), and there are at most max_routes.
Junk never makes a route: only accepted frames (validly signed when signing is on) do.

Slant ranges become horizontal ranges here, with the latest altitude each vehicle reported
(ALTITUDE.altitude_relative, -LOCAL_POSITION_NED.z or GLOBAL_POSITION_INT.relative_alt);
a vehicle that never reported one is taken to be on the ground (0 m).
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from bridges.codec import (
    ArrayDecoder,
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
from bridges.frame_batch import (
    ALTITUDE_ID,
    RANGE_ID,
    RANGE_REASONS,
    FrameTable,
    tabulate,
)
from bridges.links import Link, Peer
from bridges.mavlink import GCS_SYSTEM_ID, TRUTH_SYSTEM_ID, dialect
from bridges.range_batch import REASONS, decode_batches, to_columns
from bridges.stats import (
    IngestReport,
    LinkReport,
    LinkStats,
    SeqCounter,
    VehicleReport,
    VehicleStats,
)
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import (
    Event,
    RangeColumns,
    RangeReport,
    TruthSample,
    VehicleSeen,
    horizontal_range,
)

log = logging.getLogger(__name__)


# a new signing stream may start at most one minute behind the newest accepted timestamp
NEW_STREAM_SLACK = 60 * 100_000
# stream tails kept at once (one per (link, peer)); each is under one frame (280 bytes)
MAX_PENDING_STREAMS = 4096

_HEARTBEAT = Decoder("HEARTBEAT", ("type",))
_RANGE = Decoder("DCL_RANGE", ("distance", "distance_std", "target_system"))
_TRUTH = Decoder("DCL_GROUND_TRUTH", ("robot_system", "x", "y"))
_ALTITUDE = Decoder("ALTITUDE", ("altitude_relative",))
_LOCAL_NED = Decoder("LOCAL_POSITION_NED", ("x", "y", "z"))
_GLOBAL_INT = Decoder("GLOBAL_POSITION_INT", ("relative_alt",))
_BATCH = ArrayDecoder(
    "DCL_RANGE_BATCH",
    ("count", "time_offset_usec", "source_node", "target_node", "distance", "distance_std"),
)
_TRUTH_BATCH = ArrayDecoder("DCL_NODE_TRUTH_BATCH", ("count", "node", "x", "y"))
MAX_NODE_ID = 2**32 - 1
_NAMES: dict[int, str] = {mid: cls.msgname for mid, cls in dialect().mavlink_map.items()}
_REFUSED_IDS = {0: "broadcast_system_id", GCS_SYSTEM_ID: "gcs_system_id"}


def robot_id(node_id: int) -> int:
    """The engine's robot id of a node (a gateway's node id, or a vehicle's system id):
    the node id itself, so that a vehicle ranging on its own and through a gateway is one
    robot. The one place that maps nodes to robots."""
    return int(node_id)


def _heard(v: VehicleStats, ls: LinkStats, t_ns: int, packets: int, lost: int) -> None:
    """Count `packets` valid packets of vehicle v on link ls at t_ns, `lost` lost before them."""
    for st in (v, ls):
        st.packets += packets
        st.lost += lost
        if st.first_ns < 0:
            st.first_ns = t_ns
        st.last_ns = t_ns
        st.rate.hit_many(t_ns, packets)


@dataclass(frozen=True)
class IngestConfig:
    """signing_key: 32 bytes; when set, unsigned, wrongly signed and replayed frames are
    rejected. down_after_s: a vehicle or link is down after this much silence.
    altitude_std_m: 1-sigma of each reported altitude (enters the horizontal range's std).
    truth_system_id: the only sender whose DCL_GROUND_TRUTH is believed.
    max_routes: downlink routes kept at most (the least recently heard go first)."""

    signing_key: bytes | None = None
    down_after_s: float = 5.0
    altitude_std_m: float = 0.0
    truth_system_id: int = TRUTH_SYSTEM_ID
    max_routes: int = 1024

    def __post_init__(self) -> None:
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise SigningError(f"a signing key is 32 bytes, got {len(self.signing_key)}")
        if not (self.down_after_s > 0 and math.isfinite(self.down_after_s)):
            raise ConfigError(
                f"down_after_s must be a positive number of seconds, got {self.down_after_s}"
            )
        if not 1 <= self.truth_system_id <= 254:
            raise ConfigError(f"truth_system_id must be 1..254, got {self.truth_system_id}")
        if not 1 <= self.max_routes <= 65536:
            raise ConfigError(f"max_routes must be 1..65536, got {self.max_routes}")


Part = Event | RangeColumns


@dataclass(frozen=True)
class Decoded:
    """What one datagram or stream chunk gave.

    parts: the events in frame order, a gateway's batched ranges as `RangeColumns` (one per
    run of batch frames). events: the same with those columns as RangeReports (built when
    asked). valid_frames: frames accepted (CRC-valid, validly signed when signing is on, from
    an acceptable system id). frame_bytes (streams only; b"" for a datagram, which is
    recorded whole): those frames' bytes in order, so that feeding them back through
    `feed_stream` gives the same events."""

    parts: tuple[Part, ...] = ()
    valid_frames: int = 0
    frame_bytes: bytes = b""

    @cached_property
    def events(self) -> tuple[Event, ...]:
        out: list[Event] = []
        for p in self.parts:
            if isinstance(p, RangeColumns):
                out.extend(p.reports())
            else:
                out.append(p)
        return tuple(out)


@dataclass(eq=False)
class _Batches:
    """A run of consecutive DCL_RANGE_BATCH frames waiting to become one RangeColumns:
    their payloads and senders' stats, in frame order. A new altitude ends a run, so each
    range is projected with the altitudes known when its frame came."""

    alt_m: np.ndarray  # (256,) the altitudes by system id when the run began
    payloads: list[bytes] = field(default_factory=list)
    senders: list[VehicleStats] = field(default_factory=list)


@dataclass(frozen=True)
class Route:
    """Where a vehicle was last heard: the downlink sends its frames there only."""

    link: str
    peer: Peer
    t_ns: int


_NOTHING = Decoded()


class Ingest:
    """Turns MAVLink bytes from any number of links into domain events, with statistics."""

    def __init__(self, config: IngestConfig | None = None) -> None:
        self.config = config or IngestConfig()
        self._uav_types = uav_types()
        self._non_vehicle = non_vehicle_types()
        self._vehicles: dict[int, VehicleStats] = {}
        self._links: dict[str, LinkStats] = {}
        self._rejected: Counter[str] = Counter()
        self._unused: Counter[str] = Counter()
        self._pending: dict[tuple[str, Peer], bytes] = {}
        self._streams: dict[tuple[int, int, int], int] = {}
        self._sign_newest = 0
        self._local_ne: dict[int, tuple[float, float]] = {}  # LOCAL_POSITION_NED x, y
        self._dh_std_m = 2.0**0.5 * self.config.altitude_std_m
        self._alt_m = np.zeros(256)  # latest altitude by system id (0 m when never reported)
        self._down_ns = int(self.config.down_after_s * 1e9)

    # -- input ------------------------------------------------------------------------------
    def feed(self, data: bytes, t_ns: int, link: str, peer: Peer = None) -> Decoded:
        """What one UDP datagram holds (scanned with fresh parser state). Never raises."""
        return self._guarded(bytes(data), len(data), t_ns, link, peer, final=True)

    def feed_stream(self, data: bytes, t_ns: int, link: str, peer: Peer = None) -> Decoded:
        """What the next chunk of a byte stream (TCP, serial) completes, with one pending
        tail per (link, peer). Never raises."""
        tail = self._pending.pop((link, peer), b"")
        return self._guarded(tail + bytes(data), len(data), t_ns, link, peer, final=False)

    def feed_batch(
        self,
        datagrams: Sequence[bytes],
        t_ns: Sequence[int],
        links: Sequence[str],
        peers: Sequence[Peer] | None = None,
        joined: bool = False,
    ) -> list[Decoded]:
        """What `feed` of each datagram in turn gives, with the same stats, the plain ones
        (a vehicle's run of valid DCL_RANGE and HEARTBEAT frames: `frame_batch.tabulate`)
        decoded in array passes; each Decoded's ranges come as one RangeColumns. joined:
        the ranges of consecutive plain datagrams (ranges only, one link) come as one
        RangeColumns, with the last of them (the same events in the same order, for a
        caller that does not record each datagram's with it). Never raises."""
        datas = [bytes(d) for d in datagrams]
        peer_of = peers if peers is not None else [None] * len(datas)
        try:
            table = tabulate(datas)
        except Exception:  # the per-frame path then says what is wrong with what
            log.exception("batch decoding failed on %d datagrams", len(datas))
            return [self.feed(*a) for a in zip(datas, t_ns, links, peer_of, strict=True)]
        plain = table.plain.tolist()
        if not any(plain):
            return [self.feed(*a) for a in zip(datas, t_ns, links, peer_of, strict=True)]
        return _PlainRun(self, table, datas, t_ns, links, peer_of, joined).decoded(plain)

    def _plain_ok(self, table: FrameTable, k: int, sid: int, lo: int, hi: int) -> bool:
        """Whether plain datagram k's frames are all accepted (a refused system id, or a
        signature the per-frame path refuses, sends it there); with a signing key the
        accepted signatures' timestamps are then taken as that path takes them."""
        if sid in _REFUSED_IDS:
            return False
        key = self.config.signing_key
        if key is None:
            return True
        if not table.signed[k]:
            return False
        comp = int(table.component_id[k])
        seen: dict[tuple[int, int, int], int] = {}
        newest = self._sign_newest
        data = table.data
        for at, size in zip(table.start[lo:hi].tolist(), table.size[lo:hi].tolist(), strict=True):
            raw = data[at : at + size]
            if not signature_ok(raw, key):
                return False
            link_id, ts = signature_fields(raw)
            stream = (link_id, sid, comp)
            last = seen[stream] if stream in seen else self._streams.get(stream)
            if (last is not None and ts <= last) or (
                last is None and ts + NEW_STREAM_SLACK < newest
            ):
                return False
            seen[stream] = ts
            newest = max(newest, ts)
        self._streams.update(seen)
        self._sign_newest = newest
        return True

    def _plain_frames(
        self,
        sid: int,
        comp: int,
        seqs: tuple[int, int],
        n: int,
        inner_lost: int,
        n_bytes: int,
        t_ns: int,
        link: str,
        peer: Peer,
        all_seqs: list[int],
    ) -> tuple[VehicleStats, LinkStats]:
        """Account for a plain datagram's n frames of sender (sid, comp) as `_frame` does
        one by one: seqs, its first and last sequence numbers; inner_lost, the frames missing
        between them; all_seqs, every one (read only when the first came late)."""
        ls = self._links.get(link)
        if ls is None:
            ls = self._links[link] = LinkStats(link)
        ls.datagrams += 1
        ls.bytes += n_bytes
        v = self._vehicles.get(sid)
        if v is None:
            v = self._vehicles[sid] = VehicleStats(sid)
        if self.config.signing_key is not None:
            v.signing_accepted += n
            ls.signing_accepted += n
        v.last_link = link
        v.last_peer = peer
        seq = v.per_link.get(link)
        if seq is None:
            seq = v.per_link[link] = SeqCounter()
        elif v.last_ns >= 0 and t_ns - v.last_ns > self._down_ns:
            seq.last_seq.clear()  # back after being down: as `_frame`
        late = seq.out_of_order
        gap = seq.see(comp, seqs[0])
        if n > 1:  # the rest go forward (tabulate checked): their gaps are known
            if seq.out_of_order != late:  # unless the first was late: then one by one
                for s_ in all_seqs[1:]:
                    gap += seq.see(comp, s_)
            else:
                seq.packets += n - 1
                seq.lost += inner_lost
                seq.last_seq[comp] = seqs[1]
                gap += inner_lost
        _heard(v, ls, t_ns, n, gap)
        return v, ls

    def forget(self, link: str, peer: Peer = None) -> None:
        """Drop the pending tail of a stream that closed."""
        self._pending.pop((link, peer), None)

    def _guarded(
        self, data: bytes, n_new: int, t_ns: int, link: str, peer: Peer, final: bool
    ) -> Decoded:
        try:
            return self._ingest(data, n_new, t_ns, link, peer, final)
        except Exception:  # the bridge must survive anything a link throws at it
            log.exception("ingest failed on %d bytes from %s", len(data), link)
            self._rejected["internal_error"] += 1
            return _NOTHING

    def _ingest(
        self, data: bytes, n_new: int, t_ns: int, link: str, peer: Peer, final: bool
    ) -> Decoded:
        ls = self._links.get(link)
        if ls is None:
            ls = self._links[link] = LinkStats(link)
        ls.datagrams += 1
        ls.bytes += n_new
        counts = ScanCounts()
        frames, used = scan(data, counts, final)
        if used < len(data):
            if len(self._pending) >= MAX_PENDING_STREAMS:  # the oldest tail goes
                self._pending.pop(next(iter(self._pending)))
            self._pending[(link, peer)] = data[used:]
        if counts.noise_bytes:
            ls.noise_bytes += counts.noise_bytes
            self._rejected["noise_bytes"] += counts.noise_bytes
        if counts.cut_short:
            ls.cut_short += 1
            self._rejected["cut_short"] += 1
        events: list[Part | _Batches] = []
        frame = self._frame
        if final:  # a datagram is recorded whole, or not at all
            n_ok = 0
            for f in frames:
                n_ok += frame(f, t_ns, link, peer, ls, events)
            kept = b""
            if not n_ok:
                ls.unrecorded_bytes += n_new
        else:  # a stream keeps only its accepted frames
            raws = [f.raw for f in frames if frame(f, t_ns, link, peer, ls, events)]
            n_ok = len(raws)
            kept = b"".join(raws)
            ls.unrecorded_bytes += used - len(kept)
        if counts.bad_crc:
            self._count_bad(ls, counts.bad_crc_ids, "bad_crc")
        if counts.unknown:
            self._count_bad(ls, counts.unknown_ids, "unknown_message")
        parts = self._columns(events, t_ns, link, ls)
        if not n_ok:
            ls.unrecorded_datagrams += 1
            if not parts:
                return _NOTHING
        return Decoded(parts, n_ok, kept)

    def _columns(
        self, events: list[Part | _Batches], t_ns: int, link: str, ls: LinkStats
    ) -> tuple[Part, ...]:
        """events with each run of batch frames decoded into one RangeColumns."""
        if not any(e.__class__ is _Batches for e in events):
            return tuple(events)  # type: ignore[arg-type]
        out: list[Part] = []
        for e in events:
            if isinstance(e, _Batches):
                cols = self._decode_batches(e, t_ns, link, ls)
                if cols is not None:
                    out.append(cols)
            else:
                out.append(e)
        return tuple(out)

    def _decode_batches(
        self, run: _Batches, t_ns: int, link: str, ls: LinkStats
    ) -> RangeColumns | None:
        """A gateway's ranges between nodes, each bad entry counted on its own."""
        b = decode_batches(run.payloads)
        senders = run.senders
        if b.bad_count.any():
            for k in np.flatnonzero(b.bad_count).tolist():
                self._reject(senders[k], ls, "bad_count")
        src, dst, z, std, age = b.source, b.target, b.range_m, b.std_m, b.age_us
        if b.reason is None:
            kept = b.count.tolist()
        else:
            good = b.reason < 0
            frame = b.frame
            for k, why in zip(frame[~good].tolist(), b.reason[~good].tolist(), strict=True):
                self._reject(senders[k], ls, REASONS[why])
            kept = np.bincount(frame[good], minlength=len(senders)).tolist()
            src, dst, z, std, age = src[good], dst[good], z[good], std[good], age[good]
        for v, n in zip(senders, kept, strict=True):
            v.ranges += n
        if z.size == 0:
            return None
        return to_columns(t_ns, link, age, src, dst, z, std, run.alt_m, self._dh_std_m)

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

    def _frame(
        self,
        f: Frame,
        t_ns: int,
        link: str,
        peer: Peer,
        ls: LinkStats,
        out: list[Part | _Batches],
    ) -> bool:
        """Account for one CRC-valid frame; True if it was accepted."""
        if f.system_id in _REFUSED_IDS:
            refused = _REFUSED_IDS[f.system_id]
            self._rejected[refused] += 1
            ls.rejected[refused] += 1
            return False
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
                return False
            v.signing_accepted += 1
            ls.signing_accepted += 1
        v.last_link = link  # with last_ns below: the route to this vehicle
        v.last_peer = peer
        seq = v.per_link.get(link)
        if seq is None:
            seq = v.per_link[link] = SeqCounter()
        elif v.last_ns >= 0 and t_ns - v.last_ns > self._down_ns:
            # back after being down: the sequence may have restarted (a reboot) or wrapped any
            # number of times, so the gap says nothing about loss; count afresh from here
            seq.last_seq.clear()
        gap = seq.see(f.component_id, f.seq)
        _heard(v, ls, t_ns, 1, gap)
        mid = f.msg_id
        if mid == _RANGE.msg_id:
            self._range(f, v, t_ns, link, ls, out)
        elif mid == _BATCH.msg_id:
            run = out[-1] if out else None
            if not isinstance(run, _Batches) or run.alt_m is not self._alt_m:
                run = _Batches(self._alt_m)
                out.append(run)
            run.payloads.append(f.payload)
            run.senders.append(v)
        elif mid == _HEARTBEAT.msg_id:
            self._heartbeat(f.payload, v, t_ns, link, out)
        elif mid == _TRUTH.msg_id:
            robot, x, y = _TRUTH(f.payload)
            if f.system_id != self.config.truth_system_id:
                self._reject(v, ls, "spoofed_truth")
            elif math.isfinite(x) and math.isfinite(y):
                v.sent_truth = True
                out.append(TruthSample(t_ns, robot, float(x), float(y)))
            else:
                self._reject(v, ls, "non_finite_truth")
        elif mid == _TRUTH_BATCH.msg_id:
            self._truth_batch(f, v, t_ns, ls, out)
        elif mid == _ALTITUDE.msg_id:
            self._altitude(v, ls, _ALTITUDE(f.payload)[0])
        elif mid == _LOCAL_NED.msg_id:
            x, y, z = _LOCAL_NED(f.payload)
            self._altitude(v, ls, -z)
            if math.isfinite(x) and math.isfinite(y) and abs(x) + abs(y) < 1e6:
                self._local_ne[f.system_id] = (float(x), float(y))
        elif mid == _GLOBAL_INT.msg_id:
            self._altitude(v, ls, _GLOBAL_INT(f.payload)[0] / 1000.0)
        else:
            self._unused[_NAMES[mid]] += 1
        return True

    def _heartbeat(
        self, payload: bytes, v: VehicleStats, t_ns: int, link: str, out: list[Part | _Batches]
    ) -> None:
        (mav_type,) = _HEARTBEAT(payload)
        if mav_type not in self._non_vehicle:
            v.is_vehicle = True
            v.mav_type = mav_type
            v.is_uav = mav_type in self._uav_types
            out.append(VehicleSeen(t_ns, v.system_id, v.is_uav, link))

    def _reject(self, v: VehicleStats, ls: LinkStats, kind: str) -> None:
        self._rejected[kind] += 1
        v.rejected[kind] += 1
        ls.rejected[kind] += 1

    def _altitude(self, v: VehicleStats, ls: LinkStats, alt_m: float) -> None:
        if math.isfinite(alt_m) and abs(alt_m) < 100_000.0:
            v.altitude_m = float(alt_m)
            if 0 <= v.system_id < self._alt_m.size:  # copied: a pending run keeps its own
                alt = self._alt_m.copy()
                alt[v.system_id] = v.altitude_m
                self._alt_m = alt
        else:
            self._reject(v, ls, "bad_altitude")

    def _range(
        self,
        f: Frame,
        v: VehicleStats,
        t_ns: int,
        link: str,
        ls: LinkStats,
        out: list[Part | _Batches],
    ) -> None:
        dist, std, target = _RANGE(f.payload)
        rep = RangeReport(t_ns, f.system_id, target, dist, std, link)
        why = rep.problem()
        if why is None and target in _REFUSED_IDS:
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
            if (why := rep.problem()) is not None:  # a near-vertical pair's std overflowed
                self._reject(v, ls, why)
                return
        out.append(rep)  # usable: the session and the engine do not check it again

    def _truth_batch(
        self, f: Frame, v: VehicleStats, t_ns: int, ls: LinkStats, out: list[Part | _Batches]
    ) -> None:
        count, nodes, xs, ys = _TRUTH_BATCH(f.payload)
        if f.system_id != self.config.truth_system_id:
            self._reject(v, ls, "spoofed_truth")
            return
        if count > len(nodes):
            self._reject(v, ls, "bad_count")
            return
        v.sent_truth = True
        for k in range(count):
            x, y = xs[k], ys[k]
            if math.isfinite(x) and math.isfinite(y) and nodes[k]:
                out.append(TruthSample(t_ns, robot_id(nodes[k]), float(x), float(y)))
            else:
                self._reject(v, ls, "non_finite_truth" if nodes[k] else "bad_node")

    # -- output -----------------------------------------------------------------------------
    def altitude_m(self, system_id: int) -> float | None:
        """The latest altitude `system_id` reported (None if it never did)."""
        v = self._vehicles.get(system_id)
        return None if v is None else v.altitude_m

    def local_position_m(self, system_id: int) -> tuple[float, float] | None:
        """The latest (north, east) m `system_id` reported of itself (LOCAL_POSITION_NED)."""
        return self._local_ne.get(system_id)

    def route(self, system_id: int, now_ns: int) -> Route | None:
        """Where `system_id` was last heard, if it is up at `now_ns` and among the
        max_routes most recently heard."""
        return self.routes(now_ns).get(system_id)

    def routes(self, now_ns: int) -> dict[int, Route]:
        """Every vehicle the downlink can reach at `now_ns`: heard within down_after_s, at
        most max_routes of them (the most recently heard)."""
        down = self._down_ns
        live = [v for v in self._vehicles.values() if v.last_ns >= 0 and now_ns - v.last_ns <= down]
        if len(live) > self.config.max_routes:
            live = sorted(live, key=lambda v: -v.last_ns)[: self.config.max_routes]
        return {v.system_id: Route(v.last_link, v.last_peer, v.last_ns) for v in live}

    def vehicles(self, now_ns: int) -> tuple[VehicleReport, ...]:
        """Every vehicle heard (a vehicle HEARTBEAT or a range), by system id."""
        down = self.config.down_after_s
        return tuple(
            v.report(now_ns, down)
            for sid, v in sorted(self._vehicles.items())
            if v.is_vehicle and v.packets
        )

    def stats(self, now_ns: int, links: Iterable[Link] = ()) -> IngestReport:
        """Statistics at receive time `now_ns`. links: the open links, whose write drops
        join their LinkReport (by name)."""
        down = self.config.down_after_s
        vehicles = self.vehicles(now_ns)
        drops = {k.name: (k.dropped_frames, k.dropped_bytes) for k in links}
        reports: list[LinkReport] = []
        for name, ls in sorted(self._links.items()):
            r = ls.report(now_ns, down)
            if name in drops:
                r = replace(r, dropped_frames=drops[name][0], dropped_bytes=drops[name][1])
            reports.append(r)
        return IngestReport(
            vehicles=vehicles,
            vehicles_up=sum(1 for v in vehicles if v.up),
            truth_sources=tuple(
                v.report(now_ns, down)
                for _, v in sorted(self._vehicles.items())
                if v.sent_truth and not v.is_vehicle
            ),
            links=tuple(reports),
            rejected=dict(sorted(self._rejected.items())),
            unused=dict(sorted(self._unused.items())),
            packets=sum(ls.packets for ls in self._links.values()),
            lost=sum(ls.lost for ls in self._links.values()),
            signing=self.config.signing_key is not None,
            routes=len(self.routes(now_ns)),
            unrecorded_datagrams=sum(ls.unrecorded_datagrams for ls in self._links.values()),
            unrecorded_bytes=sum(ls.unrecorded_bytes for ls in self._links.values()),
            cut_short=sum(ls.cut_short for ls in self._links.values()),
        )


class _PlainRun:
    """`Ingest.feed_batch` over one batch: the datagrams in order, each plain one's stats
    taken datagram by datagram and its DCL_RANGE frames decoded as columns of the whole
    batch (made horizontal with the altitudes known when its datagram came)."""

    def __init__(
        self,
        ingest: Ingest,
        table: FrameTable,
        datas: list[bytes],
        t_ns: Sequence[int],
        links: Sequence[str],
        peers: Sequence[Peer],
        joined: bool,
    ) -> None:
        self.ingest, self.table, self.datas = ingest, table, datas
        self.t_ns, self.links, self.peers = t_ns, links, peers
        self.joined = joined

    def decoded(self, plain: list[bool]) -> list[Decoded]:
        ing, table = self.ingest, self.table
        first = table.first.tolist()
        counts = np.diff(table.first)
        is_range = table.msg_id == RANGE_ID
        frame_dg = np.repeat(np.arange(counts.size), counts)
        n_ranges = np.bincount(frame_dg, weights=is_range, minlength=counts.size)
        only_ranges = (n_ranges == counts).tolist()
        sids, comps = table.system_id.tolist(), table.component_id.tolist()
        lost = table.lost.tolist()
        seq_all = table.seq.tolist()
        out: list[Decoded | None] = []
        taken: list[tuple[int, VehicleStats, LinkStats, np.ndarray, list[Part]]] = []
        plain_frames, others = ing._plain_frames, self._others
        for k, data in enumerate(self.datas):
            t, link, peer = self.t_ns[k], self.links[k], self.peers[k]
            lo, hi = first[k], first[k + 1]
            if not plain[k] or not ing._plain_ok(table, k, sids[k], lo, hi):
                out.append(ing._guarded(data, len(data), t, link, peer, final=True))
                continue
            try:
                seqs = (seq_all[lo], seq_all[hi - 1])
                v, ls = plain_frames(
                    sids[k], comps[k], seqs, hi - lo, lost[k], len(data), t, link, peer,
                    seq_all[lo:hi] if hi - lo > 1 else [],
                )  # fmt: skip
                seen: list[Part] = []
                if not only_ranges[k]:  # HEARTBEATs, ALTITUDEs: in order
                    others(lo, hi, v, ls, t, link, seen)
                taken.append((k, v, ls, ing._alt_m, seen))
                out.append(None)
            except Exception:  # as `_guarded`: the bridge survives anything
                log.exception("ingest failed on %d bytes from %s", len(data), link)
                ing._rejected["internal_error"] += 1
                out.append(_NOTHING)
        for k, parts in self._ranges(taken, is_range, frame_dg):
            out[k] = Decoded(parts, first[k + 1] - first[k], b"")
        return out  # type: ignore[return-value]

    def _others(
        self,
        lo: int,
        hi: int,
        v: VehicleStats,
        ls: LinkStats,
        t_ns: int,
        link: str,
        seen: list[Part],
    ) -> None:
        """The datagram's HEARTBEATs and ALTITUDEs in order: each HEARTBEAT's VehicleSeen,
        after a placeholder (its index) for each range before it, so that the events keep
        their order."""
        table, data = self.table, self.table.data
        ids = table.msg_id[lo:hi].tolist()
        starts = table.start[lo:hi].tolist()
        for j, mid in enumerate(ids):
            if mid == RANGE_ID:
                seen.append(lo + j)  # type: ignore[arg-type]
                continue
            at = starts[j]
            payload = data[at + 10 : at + 10 + data[at + 1]]
            if mid == ALTITUDE_ID:  # before every range of the datagram (tabulate checked)
                self.ingest._altitude(v, ls, _ALTITUDE(payload)[0])
            else:
                events: list[Part | _Batches] = []
                self.ingest._heartbeat(payload, v, t_ns, link, events)
                seen.extend(events)  # type: ignore[arg-type]

    def _ranges(
        self,
        taken: list[tuple[int, VehicleStats, LinkStats, np.ndarray, list[Part]]],
        is_range: np.ndarray,
        frame_dg: np.ndarray,
    ) -> Iterator[tuple[int, tuple[Part, ...]]]:
        """Each taken datagram's parts: its usable ranges as one RangeColumns (per run
        between HEARTBEATs), every refused one counted as the per-frame path counts it."""
        ing, table = self.ingest, self.table
        reason = table.reason.copy()
        reason[~is_range] = -2
        z, std = table.range_m, table.std_m
        src = table.system_id[frame_dg]
        t_all = np.asarray(self.t_ns, dtype=np.int64)[frame_dg]
        tgt = table.target
        flo = table.first.tolist()
        refused = np.flatnonzero(reason >= 0)
        if refused.size:
            owner = {k: (v, ls) for k, v, ls, _, _ in taken}
            for j, why in zip(refused.tolist(), reason[refused].tolist(), strict=True):
                vl = owner.get(int(frame_dg[j]))
                if vl is not None:
                    ing._reject(vl[0], vl[1], RANGE_REASONS[why])
        good = reason == -1
        n_good = np.bincount(frame_dg, weights=good, minlength=len(flo) - 1).astype(np.int64)
        usable = n_good.tolist()
        for k, v, _, _, _ in taken:
            if usable[k]:
                v.is_vehicle = True
                v.ranges += usable[k]
        z, std, good = self._horizontal(taken, z, std, good, src, tgt, frame_dg)
        cum = np.zeros(good.size + 1, dtype=np.int64)
        np.cumsum(good, out=cum[1:])
        count_good = cum.tolist()

        def columns(lo: int, hi: int, link: str) -> tuple[Part, ...]:
            if count_good[hi] - count_good[lo] == hi - lo:  # all usable: views of the batch's
                return (
                    RangeColumns(t_all[lo:hi], src[lo:hi], tgt[lo:hi], z[lo:hi], std[lo:hi], link),
                )
            return _columns(good, lo, hi, t_all, src, tgt, z, std, link)

        run_of: list[int] = []  # joined: consecutive datagrams of ranges only, one link
        for k, _, _, _, seen in taken:
            lo, hi = flo[k], flo[k + 1]
            link = self.links[k]
            if run_of and (seen or k != run_of[-1] + 1 or link != self.links[run_of[-1]]):
                yield from self._joined(run_of, flo, columns)
                run_of = []
            if not seen:
                if self.joined:
                    run_of.append(k)
                else:
                    yield k, columns(lo, hi, link)
                continue
            parts: list[Part] = []
            run: list[int] = []
            for p in [*seen, None]:
                if isinstance(p, int):
                    run.append(p)
                    continue
                if run:
                    parts.extend(columns(run[0], run[-1] + 1, link))
                    run = []
                if p is not None:
                    parts.append(p)
            yield k, tuple(parts)
        if run_of:
            yield from self._joined(run_of, flo, columns)

    def _joined(
        self, ks: list[int], flo: list[int], columns: Callable[[int, int, str], tuple[Part, ...]]
    ) -> Iterator[tuple[int, tuple[Part, ...]]]:
        """A run of datagrams' ranges as one RangeColumns, given with the last of them."""
        for k in ks[:-1]:
            yield k, ()
        yield ks[-1], columns(flo[ks[0]], flo[ks[-1] + 1], self.links[ks[0]])

    def _horizontal(
        self,
        taken: list[tuple[int, VehicleStats, LinkStats, np.ndarray, list[Part]]],
        z: np.ndarray,
        std: np.ndarray,
        good: np.ndarray,
        src: np.ndarray,
        tgt: np.ndarray,
        frame_dg: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The usable slant ranges made horizontal as `Ingest._range` does, each with the
        altitudes of its datagram's time; a range whose std overflowed is refused there."""
        ing = self.ingest
        dh_std = ing._dh_std_m
        first = self.table.first
        groups: dict[int, tuple[np.ndarray, list[int]]] = {}
        level: dict[int, bool] = {}  # per altitude array (a run shares one): all zero?
        for k, _, _, alt, _ in taken:
            flat = level.get(id(alt))
            if flat is None:
                flat = level[id(alt)] = not dh_std and not alt.any()
            if not flat:
                groups.setdefault(id(alt), (alt, []))[1].append(k)
        if not groups:
            return z, std, good
        z, std, good = z.copy(), std.copy(), good.copy()
        owner = {k: (v, ls) for k, v, ls, _, _ in taken}
        for alt, ks in groups.values():
            at = np.concatenate([np.arange(first[k], first[k + 1]) for k in ks])
            at = at[good[at]]
            dh = alt[src[at]] - alt[tgt[at]]
            proj = at[(dh != 0.0) | bool(dh_std)]
            dh_of = dict(zip(at.tolist(), dh.tolist(), strict=True))
            for j in proj.tolist():
                try:
                    h_m, h_std = horizontal_range(float(z[j]), dh_of[j], float(std[j]), dh_std)
                except (ArithmeticError, ValueError):  # the per-frame path's internal error
                    ing._rejected["internal_error"] += 1
                    good[j] = False
                    continue
                why = RangeReport(0, int(src[j]), int(tgt[j]), h_m, h_std).problem()
                if why is not None:
                    vl = owner[int(frame_dg[j])]
                    ing._reject(vl[0], vl[1], why)
                    good[j] = False
                else:
                    z[j], std[j] = h_m, h_std
        return z, std, good


def _columns(
    good: np.ndarray,
    lo: int,
    hi: int,
    t_ns: np.ndarray,
    src: np.ndarray,
    tgt: np.ndarray,
    z: np.ndarray,
    std: np.ndarray,
    link: str,
) -> tuple[Part, ...]:
    """The usable ranges among frames lo:hi as one RangeColumns (() if none)."""
    g = good[lo:hi]
    if g.all():
        return (RangeColumns(t_ns[lo:hi], src[lo:hi], tgt[lo:hi], z[lo:hi], std[lo:hi], link),)
    if not g.any():
        return ()
    s = slice(lo, hi)
    return (RangeColumns(t_ns[s][g], src[s][g], tgt[s][g], z[s][g], std[s][g], link),)
