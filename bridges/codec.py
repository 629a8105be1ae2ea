"""MAVLink frame scanning and the few decoders the bridge needs, fast and total.

`scan` walks a byte string and returns every frame whose CRC checks (v1 and v2), with the
noise, bad-CRC and unknown-id bytes counted instead of raised. It resynchronises one byte
after any frame that fails, so a stray 0xFD with a fake length never swallows the valid
frames behind it. The CRC (X.25 / MCRF4XX) runs in C: a reflected CRC equals the bit
reversal of `binascii.crc_hqx` over bit-reversed bytes.

The work spent on candidates that fail is bounded per call: at most
`failed_budget(len(data))` failed candidates and `len(data) + CRC_SLACK_BYTES` bytes of
failed CRCs. A datagram made of fake frame headers then costs about what random noise of its
size costs (benchmarks/bench_ingest.py measures the ratio); the rest of it is counted as
noise and the call as cut short (`ScanCounts.cut_short`).

Message definitions (crc_extra, wire layout) come from the generated dialect, so the codec
agrees with pymavlink by construction; tests check it against pymavlink's own parser.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from binascii import crc_hqx
from dataclasses import dataclass, field
from typing import Any

from bridges.mavlink import dialect

_REV = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))
_V1, _V2 = 0xFE, 0xFD
_SIGNED = 0x01
SIGNATURE_LEN = 13
# failed frame candidates allowed per scan: random noise has one 0xFD/0xFE per 128 bytes
FAILED_BASE = 16
FAILED_PER_BYTES = 128
# bytes of failed CRCs allowed per scan: its size, plus slack for a short datagram
CRC_SLACK_BYTES = 512


def failed_budget(n_bytes: int) -> int:
    """Failed frame candidates (bad flags, truncated, unknown id, bad CRC) allowed in
    `n_bytes` before the scan stops: random noise holds one per 128 bytes on average, so
    this is over twice what noise of that size holds (an MTU of noise: 11.5 of 27)."""
    return FAILED_BASE + n_bytes // FAILED_PER_BYTES


def x25_crc(data: bytes) -> int:
    """MAVLink's CRC-16/MCRF4XX of `data` (same as pymavlink's x25crc)."""
    c = crc_hqx(data.translate(_REV), 0xFFFF)
    return (_REV[c & 0xFF] << 8) | _REV[c >> 8]


_CRC_EXTRA: dict[int, int] = {mid: cls.crc_extra for mid, cls in dialect().mavlink_map.items()}
_CRC_EXTRA_REV: dict[int, bytes] = {mid: bytes([_REV[x]]) for mid, x in _CRC_EXTRA.items()}


@dataclass(slots=True)
class Frame:
    """One CRC-valid frame. payload is zero-extended to the message's full wire size."""

    msg_id: int
    system_id: int
    component_id: int
    seq: int
    payload: bytes
    signed: bool
    raw: bytes


@dataclass(slots=True)
class ScanCounts:
    """What `scan` threw away: noise bytes between frames, bad-CRC and unknown-id frames."""

    noise_bytes: int = 0
    bad_crc: int = 0
    unknown: int = 0
    cut_short: int = 0
    bad_crc_ids: list[int] = field(default_factory=list)
    unknown_ids: list[int] = field(default_factory=list)


def scan(data: bytes, counts: ScanCounts, final: bool = True) -> tuple[list[Frame], int]:
    """Frames in `data`; returns (frames, consumed).

    final: True for a datagram (a truncated frame at the end is noise); False for a stream
    (the tail from the first incomplete frame is left unconsumed, to prepend to the next read).
    A scan whose failed candidates exceed the budget stops there: the rest is noise, it is
    counted in `counts.cut_short`, and all of `data` is consumed.
    """
    frames: list[Frame] = []
    n = len(data)
    i = 0
    crc_extra_rev = _CRC_EXTRA_REV
    failures_left = failed_budget(n)
    crc_bytes_left = n + CRC_SLACK_BYTES
    while i < n:
        j2 = data.find(b"\xfd", i)
        j1 = data.find(b"\xfe", i)
        if j2 < 0 and j1 < 0:
            counts.noise_bytes += n - i
            return frames, n
        j = j2 if j1 < 0 or (0 <= j2 < j1) else j1
        counts.noise_bytes += j - i
        i = j
        if failures_left <= 0:
            counts.cut_short += 1
            counts.noise_bytes += n - i
            return frames, n
        if data[i] == _V2:
            if i + 10 > n:
                if not final:
                    break
                counts.noise_bytes += 1
                failures_left -= 1
                i += 1
                continue
            plen = data[i + 1]
            iflags = data[i + 2]
            if iflags & ~_SIGNED:
                counts.noise_bytes += 1
                failures_left -= 1
                i += 1
                continue
            end = i + 12 + plen
            total = end + (SIGNATURE_LEN if iflags & _SIGNED else 0)
            if total > n:
                if not final:
                    break
                counts.noise_bytes += 1
                failures_left -= 1
                i += 1
                continue
            msg_id = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            sys_id, comp_id, seq = data[i + 5], data[i + 6], data[i + 4]
            hdr = 10
        else:
            if i + 6 > n:
                if not final:
                    break
                counts.noise_bytes += 1
                failures_left -= 1
                i += 1
                continue
            plen = data[i + 1]
            end = i + 8 + plen
            total = end
            if total > n:
                if not final:
                    break
                counts.noise_bytes += 1
                failures_left -= 1
                i += 1
                continue
            msg_id = data[i + 5]
            sys_id, comp_id, seq = data[i + 3], data[i + 4], data[i + 2]
            iflags = 0
            hdr = 6
        rev = crc_extra_rev.get(msg_id)
        if rev is None:
            counts.unknown += 1
            counts.unknown_ids.append(sys_id)
            counts.noise_bytes += 1
            failures_left -= 1
            i += 1
            continue
        c = crc_hqx(data[i + 1 : end - 2].translate(_REV) + rev, 0xFFFF)
        if ((_REV[c & 0xFF] << 8) | _REV[c >> 8]) != (data[end - 2] | (data[end - 1] << 8)):
            counts.bad_crc += 1
            counts.bad_crc_ids.append(sys_id)
            counts.noise_bytes += 1
            failures_left -= 1
            crc_bytes_left -= end - i
            if crc_bytes_left <= 0:
                failures_left = 0
            i += 1
            continue
        frames.append(
            Frame(
                msg_id, sys_id, comp_id, seq, data[i + hdr : end - 2], bool(iflags), data[i:total]
            )
        )
        i = total
    return frames, i


def signature_fields(raw: bytes) -> tuple[int, int]:
    """(link_id, timestamp) of a signed v2 frame (timestamp in 10 us units since 2015)."""
    sig = raw[-SIGNATURE_LEN:]
    lo, hi = struct.unpack_from("<IH", sig, 1)
    return sig[0], lo + (hi << 32)


def signature_ok(raw: bytes, key: bytes) -> bool:
    """Whether a signed v2 frame's 6-byte signature matches `key`."""
    return hmac.compare_digest(hashlib.sha256(key + raw[:-6]).digest()[:6], raw[-6:])


class Decoder:
    """Unpack selected fields of one message type from a (possibly trimmed) payload."""

    def __init__(self, name: str, fields: tuple[str, ...]) -> None:
        d = dialect()
        cls: Any = d.mavlink_map[getattr(d, f"MAVLINK_MSG_ID_{name}")]
        self.msg_id: int = cls.id
        self._struct: struct.Struct = cls.unpacker
        self._size: int = cls.unpacker.size
        self._index = tuple(cls.ordered_fieldnames.index(f) for f in fields)
        self._cls = cls

    def _unpack(self, payload: bytes) -> tuple[Any, ...]:
        """Every field, a trimmed payload's zeros restored (MAVLink 2 drops trailing zeros)."""
        if len(payload) < self._size:
            payload = payload + bytes(self._size - len(payload))
        return self._struct.unpack_from(payload)

    def __call__(self, payload: bytes) -> tuple[Any, ...]:
        if len(payload) < self._size:  # `_unpack`, inlined: every DCL_RANGE frame comes here
            payload = payload + bytes(self._size - len(payload))
        t = self._struct.unpack_from(payload)
        return tuple(t[k] for k in self._index)


class ArrayDecoder(Decoder):
    """Unpack selected fields of one message type that has array fields: each array field
    comes back as a tuple of its values, each scalar as its value."""

    def __init__(self, name: str, fields: tuple[str, ...]) -> None:
        super().__init__(name, fields)
        spans: dict[str, tuple[int, int]] = {}
        pos = 0
        for fname, n in zip(self._cls.ordered_fieldnames, self._cls.array_lengths, strict=True):
            spans[fname] = (pos, n)
            pos += max(n, 1)
        self._spans = tuple(spans[f] for f in fields)

    def __call__(self, payload: bytes) -> tuple[Any, ...]:
        t = self._unpack(payload)
        return tuple(t[p] if n == 0 else t[p : p + n] for p, n in self._spans)


def uav_types() -> frozenset[int]:
    """MAV_TYPE values that fly (fixed wing, rotorcraft, VTOL, balloon, kite, ...)."""
    words = (
        "WING",
        "ROTOR",
        "COAXIAL",
        "HELICOPTER",
        "AIRSHIP",
        "BALLOON",
        "KITE",
        "PARAFOIL",
        "VTOL",
        "ROCKET",
    )
    enum = dialect().enums["MAV_TYPE"]
    return frozenset(
        k
        for k, e in enum.items()
        if any(w in e.name for w in words) and not e.name.endswith("ENUM_END")
    )


def non_vehicle_types() -> frozenset[int]:
    """MAV_TYPE values of components that are not vehicles (GCS, gimbal, camera, ...)."""
    names = (
        "GCS",
        "ONBOARD_CONTROLLER",
        "GIMBAL",
        "ADSB",
        "CAMERA",
        "CHARGING_STATION",
        "FLARM",
        "SERVO",
        "ODID",
        "BATTERY",
        "PARACHUTE",
        "LOG",
        "OSD",
        "IMU",
        "GPS",
        "WINCH",
        "ILLUMINATOR",
        "GRIPPER",
        "ANTENNA_TRACKER",
    )
    enum = dialect().enums["MAV_TYPE"]
    return frozenset(k for k, e in enum.items() if e.name.removeprefix("MAV_TYPE_") in names)
