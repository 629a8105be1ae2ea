"""Many datagrams' MAVLink frames checked and decoded in array passes (no state).

A vehicle's datagram is usually a run of back-to-back, CRC-valid MAVLink 2 frames of one
sender: its DCL_RANGE reports, sometimes with a HEARTBEAT or its ALTITUDE first, with sequence numbers going
forward. `tabulate` finds such
"plain" datagrams among a batch and decodes their frames as columns (headers, CRCs and
DCL_RANGE fields in numpy passes over all of them at once); every other datagram (noise, a
bad CRC, an unknown id, MAVLink 1, several senders, a late or repeated frame inside
the datagram, other message types) is left to the per-frame scan, which counts it exactly.
`Ingest.feed_batch` applies the stateful part (sequence and loss, rates, signing) datagram
by datagram, in order.

The CRC is MAVLink's CRC-16/MCRF4XX, table-driven over one byte column at a time; the wire
layouts come from the generated dialect (`range_batch.wire_dtype`), so they agree with
pymavlink by construction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bridges.codec import _CRC_EXTRA, SIGNATURE_LEN
from bridges.mavlink import dialect
from bridges.range_batch import wire_dtype
from dcl_gcs.events import MAX_RANGE_M

_D = dialect()
RANGE_ID: int = _D.MAVLINK_MSG_ID_DCL_RANGE
HEARTBEAT_ID: int = _D.MAVLINK_MSG_ID_HEARTBEAT
ALTITUDE_ID: int = _D.MAVLINK_MSG_ID_ALTITUDE
RANGE_DTYPE = wire_dtype("DCL_RANGE")
_SIZES = {
    RANGE_ID: RANGE_DTYPE.itemsize,
    HEARTBEAT_ID: wire_dtype("HEARTBEAT").itemsize,
    ALTITUDE_ID: wire_dtype("ALTITUDE").itemsize,
}
_V2 = 0xFD
_HEADER = 10
# why a DCL_RANGE is refused, in the order the per-frame path checks (RangeReport.problem,
# then the target's system id)
RANGE_REASONS = ("self_range", "non_finite", "negative", "absurd", "bad_std", "bad_target")
_REFUSED_TARGETS = (0, 255)


def _crc_tables() -> tuple[np.ndarray, np.ndarray]:
    """The CRC's state after one byte and after two bytes (uint16, 256 and 65536 entries):
    a 16-bit register fed 16 bits is replaced by the table's value at register ^ word."""
    v = np.arange(1 << 16, dtype=np.uint32)
    tables = []
    for bits in (8, 16):
        c = v[: 1 << bits].copy()
        for _ in range(bits):
            c = np.where(c & 1, (c >> 1) ^ 0x8408, c >> 1)
        tables.append(c.astype(np.uint16))
    return tables[0], tables[1]


_TABLE8, _TABLE16 = _crc_tables()


def x25_crcs(rows: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """CRC-16/MCRF4XX of each row of `rows` ((n, k) uint8) followed by its crc_extra byte
    (`extra`, (n,)): (n,) uint16, as `codec.x25_crc` of each (two bytes a step)."""
    n, k = rows.shape
    if k % 2:  # the extra byte completes the last word
        m = np.empty((n, k + 1), dtype=np.uint8)
        m[:, :k] = rows
        m[:, k] = extra
        last = None
    else:
        m = np.ascontiguousarray(rows)
        last = extra
    crc = np.full(n, 0xFFFF, dtype=np.uint16)
    table = _TABLE16
    for word in m.view("<u2").T:
        crc = table[crc ^ word]
    if last is not None:
        crc = (crc >> 8) ^ _TABLE8[(crc ^ last.astype(np.uint16)) & 0xFF]
    return crc


@dataclass(frozen=True, eq=False)
class FrameTable:
    """The frames of a batch's plain datagrams (d datagrams, n frames in all).

    plain: (d,) bool; for a plain datagram k its frames are first[k]:first[k + 1] (first:
    (d + 1,) int64; a datagram that is not plain has none). Per datagram: system_id,
    component_id (d,) int64, signed (d,) bool, lost (d,) int64 frames missing between
    its frames (from their sequence numbers). Per frame, in order: msg_id, seq, (n,) int64;
    start (n,) int64 offsets of the frames in `data` (the datagrams joined); size (n,) their
    lengths. For the DCL_RANGE frames (the rest hold zeros): target (n,) int64, range_m,
    std_m (n,) float64 (the wire's float32 values), reason (n,) int8 (-1 usable, else an
    index into RANGE_REASONS)."""

    plain: np.ndarray
    first: np.ndarray
    system_id: np.ndarray
    component_id: np.ndarray
    signed: np.ndarray
    lost: np.ndarray
    msg_id: np.ndarray
    seq: np.ndarray
    start: np.ndarray
    size: np.ndarray
    target: np.ndarray
    range_m: np.ndarray
    std_m: np.ndarray
    reason: np.ndarray
    data: bytes


def _frame_starts(data: bytes, at: int, out: list[int]) -> bool:
    """Append the offsets (shifted by `at`) of back-to-back MAVLink 2 frames that exactly
    fill `data`; False (out partly filled) if it is not such a run."""
    n = len(data)
    if n < 12 or data[0] != _V2:
        return False
    flags = data[2]
    if flags & ~1:
        return False
    size = 12 + data[1] + (SIGNATURE_LEN if flags else 0)
    k = n // size
    if k * size == n:  # one frame length: every header checked in three slices
        head = data[0::size]
        if (
            head == b"\xfd" * k
            and data[1::size] == data[1:2] * k
            and data[2::size] == data[2:3] * k
        ):
            out.extend(range(at, at + n, size))
            return True
    i = 0
    while i < n:
        if n - i < 12 or data[i] != _V2 or data[i + 2] != flags:
            return False
        out.append(at + i)
        i += 12 + data[i + 1] + (SIGNATURE_LEN if flags else 0)
    return i == n


def tabulate(datagrams: Sequence[bytes]) -> FrameTable:
    """The plain datagrams among `datagrams` and their frames as columns (see FrameTable)."""
    d = len(datagrams)
    starts: list[int] = []
    plain_of: list[bool] = []
    count_of: list[int] = []
    at = 0
    for data in datagrams:
        before = len(starts)
        ok = _frame_starts(data, at, starts)
        plain_of.append(ok)
        if ok:
            count_of.append(len(starts) - before)
        else:
            count_of.append(0)
            del starts[before:]
        at += len(data)
    plain = np.array(plain_of, dtype=bool)
    counts = np.array(count_of, dtype=np.int64)
    data = b"".join(datagrams)
    buf = np.frombuffer(data, dtype=np.uint8)
    st = np.array(starts, dtype=np.int64)
    dg = np.repeat(np.arange(d), counts)
    first = np.zeros(d + 1, dtype=np.int64)
    np.cumsum(counts, out=first[1:])
    head = buf[st[:, None] + np.arange(_HEADER)].astype(np.int64)  # (n, 10) headers
    plen = head[:, 1]
    signed = head[:, 2].astype(bool)
    seq, sys_id, comp = head[:, 4], head[:, 5], head[:, 6]
    mid = head[:, 7] | (head[:, 8] << 8) | (head[:, 9] << 16)
    is_range = mid == RANGE_ID
    is_alt = mid == ALTITUDE_ID
    bad = ~(is_range | is_alt | (mid == HEARTBEAT_ID))
    kinds = [is_range, is_alt]
    bad |= plen > np.select(kinds, [_SIZES[RANGE_ID], _SIZES[ALTITUDE_ID]], _SIZES[HEARTBEAT_ID])
    # one sender and component per datagram, its sequence going forward inside it, and an
    # altitude before its ranges (they are made horizontal with it)
    lead = first[:-1][dg]
    if is_alt.any():
        ranges_before = np.cumsum(is_range) - is_range
        bad |= is_alt & (ranges_before != ranges_before[lead])
    bad |= (sys_id != sys_id[lead]) | (comp != comp[lead])
    inner = np.flatnonzero(st != st[lead])
    gap = np.zeros(st.size, dtype=np.int64)
    gap[inner] = (seq[inner] - seq[inner - 1] - 1) & 0xFF
    bad |= gap >= 128  # a late or repeated frame: `SeqCounter.see` one by one
    extra = np.select(
        kinds, [_CRC_EXTRA[RANGE_ID], _CRC_EXTRA[ALTITUDE_ID]], _CRC_EXTRA[HEARTBEAT_ID]
    ).astype(np.uint8)
    for p in np.unique(plen[~bad]).tolist():  # the CRC, per payload length
        rows_at = np.flatnonzero((plen == p) & ~bad)
        cols = st[rows_at, None] + np.arange(1, _HEADER + p)
        end = st[rows_at] + _HEADER + p
        wire = buf[end].astype(np.uint16) | (buf[end + 1].astype(np.uint16) << 8)
        bad[rows_at] = x25_crcs(buf[cols], extra[rows_at]) != wire
    if bad.any():
        plain[np.unique(dg[bad])] = False
    target, range_m, std_m, reason = _ranges(buf, st, plen, is_range, sys_id)
    size = 12 + plen + np.where(signed, SIGNATURE_LEN, 0)
    lost = np.zeros(d, dtype=np.int64)
    if st.size:
        np.add.at(lost, dg, gap)
    lead_of = np.minimum(first[:-1], max(st.size - 1, 0))  # a datagram's first frame

    def per_datagram(col: np.ndarray) -> np.ndarray:
        return col[lead_of] if st.size else np.zeros(d, dtype=col.dtype)

    return FrameTable(
        plain=plain,
        first=first,
        system_id=per_datagram(sys_id),
        component_id=per_datagram(comp),
        signed=per_datagram(signed),
        lost=lost,
        msg_id=mid,
        seq=seq,
        start=st,
        size=size,
        target=target,
        range_m=range_m,
        std_m=std_m,
        reason=reason,
        data=data,
    )


def _ranges(
    buf: np.ndarray, st: np.ndarray, plen: np.ndarray, is_range: np.ndarray, sys_id: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The DCL_RANGE fields of every frame (zeros elsewhere) and why each is refused."""
    n = st.size
    target = np.zeros(n, dtype=np.int64)
    range_m = np.zeros(n)
    std_m = np.zeros(n)
    reason = np.full(n, -1, dtype=np.int8)
    at = np.flatnonzero(is_range)
    if at.size:
        width = RANGE_DTYPE.itemsize
        pos = st[at, None] + _HEADER + np.arange(width)
        if (plen[at] == width).all():
            rows = buf[pos]
        else:  # trimmed payloads: their zeros restored
            have = np.arange(width) < np.minimum(plen[at], width)[:, None]
            rows = np.where(have, buf[np.minimum(pos, buf.size - 1)], 0).astype(np.uint8)
        rec = rows.reshape(-1).view(RANGE_DTYPE)
        z = rec["distance"].astype(np.float64)
        sd = rec["distance_std"].astype(np.float64)
        tgt = rec["target_system"].astype(np.int64)
        checks = (
            sys_id[at] == tgt,
            ~np.isfinite(z),
            z < 0,
            z > MAX_RANGE_M,
            ~(np.isfinite(sd) & (sd >= 0)),
            (tgt == _REFUSED_TARGETS[0]) | (tgt == _REFUSED_TARGETS[1]),
        )
        why = np.full(at.size, -1, dtype=np.int8)
        for k in range(len(checks) - 1, -1, -1):  # the first failed check wins
            why[checks[k]] = k
        target[at], range_m[at], std_m[at], reason[at] = tgt, z, sd, why
    return target, range_m, std_m, reason
