"""DCL_RANGE_BATCH payloads decoded as columns: one `np.frombuffer` over a datagram's batch
frames instead of a Python object per range (the gateway path carries 10,000 robots).

The wire layout (field order, types, array lengths) comes from the generated dialect, so it
agrees with pymavlink by construction; tests check the columns against pymavlink's decode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bridges.mavlink import dialect
from dcl_gcs.events import MAX_RANGE_M, RangeColumns, horizontal_range

_NUMPY_TYPES = {
    "uint64_t": "<u8",
    "int64_t": "<i8",
    "uint32_t": "<u4",
    "int32_t": "<i4",
    "uint16_t": "<u2",
    "int16_t": "<i2",
    "uint8_t": "u1",
    "int8_t": "i1",
    "char": "S1",
    "float": "<f4",
    "double": "<f8",
}


def wire_dtype(name: str) -> np.dtype[Any]:
    """The numpy structured dtype of message `name`'s full (untrimmed) wire payload."""
    d = dialect()
    cls: Any = d.mavlink_map[getattr(d, f"MAVLINK_MSG_ID_{name}")]
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    for fname, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        t = _NUMPY_TYPES[types[fname]]
        fields.append((fname, t, (n,)) if n else (fname, t))
    dt = np.dtype(fields)
    if dt.itemsize != cls.unpacker.size:
        raise RuntimeError(f"{name}: numpy layout {dt.itemsize} B, wire {cls.unpacker.size} B")
    return dt


BATCH_DTYPE = wire_dtype("DCL_RANGE_BATCH")
BATCH_SIZE = BATCH_DTYPE.itemsize
PER_FRAME = BATCH_DTYPE["source_node"].shape[0]

# why an entry is refused, in the order RangeReport.problem and the ingest check them
REASONS = ("self_range", "non_finite", "negative", "absurd", "bad_std", "bad_node")


@dataclass(frozen=True, eq=False)
class BatchColumns:
    """The entries of some DCL_RANGE_BATCH frames, in frame order (k entries in all).

    count: (frames,) int64 entries taken from each frame; bad_count: (frames,) bool, frames
    whose count passes PER_FRAME (none of their entries is taken); age_us, source, target:
    (k,) int64; range_m, std_m: (k,) float64 (the wire's float32 values); reason: None when
    every entry is usable, else (k,) int8: -1 for a usable entry, else an index into
    REASONS."""

    count: np.ndarray
    bad_count: np.ndarray
    age_us: np.ndarray
    source: np.ndarray
    target: np.ndarray
    range_m: np.ndarray
    std_m: np.ndarray
    reason: np.ndarray | None

    @property
    def frame(self) -> np.ndarray:
        """(k,) int64 index of each entry's frame."""
        return np.repeat(np.arange(self.count.size), self.count)


def decode_batches(payloads: list[bytes]) -> BatchColumns:
    """The entries of DCL_RANGE_BATCH payloads (each possibly trimmed of trailing zeros)."""
    full = b"".join(p if len(p) == BATCH_SIZE else p.ljust(BATCH_SIZE, b"\0") for p in payloads)
    arr = np.frombuffer(full, dtype=BATCH_DTYPE)
    count = arr["count"].astype(np.int64)
    if count.min() == PER_FRAME == count.max():  # full frames (all but a tick's last)
        bad_count = np.zeros(count.size, dtype=bool)

        def column(name: str, dtype: type) -> np.ndarray:
            return arr[name].reshape(-1).astype(dtype)

    else:
        bad_count = count > PER_FRAME
        count[bad_count] = 0
        mask = np.arange(PER_FRAME) < count[:, None]  # (frames, PER_FRAME)

        def column(name: str, dtype: type) -> np.ndarray:
            return arr[name][mask].astype(dtype)

    src = column("source_node", np.int64)
    dst = column("target_node", np.int64)
    z = column("distance", np.float64)
    std = column("distance_std", np.float64)
    age = column("time_offset_usec", np.int64)
    checks = (
        src == dst,
        ~np.isfinite(z),
        z < 0,
        z > MAX_RANGE_M,
        ~(np.isfinite(std) & (std >= 0)),
        (src == 0) | (dst == 0),
    )
    bad = checks[0] | checks[1] | checks[2] | checks[3] | checks[4] | checks[5]
    reason = None
    if bad.any():
        reason = np.full(z.size, -1, dtype=np.int8)
        for k in range(len(checks) - 1, -1, -1):  # the first failed check wins
            reason[checks[k]] = k
    return BatchColumns(count, bad_count, age, src, dst, z, std, reason)


def to_columns(
    t_ns: int,
    link: str,
    age_us: np.ndarray,
    source: np.ndarray,
    target: np.ndarray,
    range_m: np.ndarray,
    std_m: np.ndarray,
    alt_m: np.ndarray,
    dh_std_m: float,
) -> RangeColumns:
    """Usable entries (k,) received at t_ns as RangeColumns: each time t_ns minus its age,
    each slant range made horizontal with the altitudes alt_m ((256,) by system id; a node
    id above that is on the ground) as `horizontal_range` does it, value for value."""
    z, std = range_m, std_m
    if dh_std_m or alt_m.any():
        top = alt_m.size - 1
        dh = np.where(source <= top, alt_m[np.minimum(source, top)], 0.0) - np.where(
            target <= top, alt_m[np.minimum(target, top)], 0.0
        )
        proj = np.ones(z.size, dtype=bool) if dh_std_m else dh != 0.0
        if proj.any():  # the scalar function: numpy's pow differs from it in the last bit
            hz = [
                horizontal_range(a, h, e, dh_std_m)
                for a, h, e in zip(
                    z[proj].tolist(), dh[proj].tolist(), std[proj].tolist(), strict=True
                )
            ]
            z, std = z.copy(), std.copy()
            z[proj], std[proj] = np.array(hz, dtype=np.float64).reshape(-1, 2).T
    t = np.full(z.size, t_ns, dtype=np.int64) if not age_us.any() else t_ns - 1000 * age_us
    return RangeColumns(t, source, target, z, std, link)
