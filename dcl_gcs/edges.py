"""The engine's edge store: the latest measurement of each undirected edge, as sorted arrays.

Edges are keyed by robot ids a < b (each in 0..2**32-1) packed as `a << 32 | b`, kept sorted,
so the store's order is the (a, b) order and a batch of reports updates it with a few numpy
passes: the report that wins an edge is the one with the latest time (the later in the batch
on a tie), and it replaces the stored one when its time is not older.
"""

from __future__ import annotations

import numpy as np

from dcl_gcs.errors import ConfigError

MAX_ID = 2**32 - 1
_SHIFT = np.uint64(32)
_LOW = np.uint64(MAX_ID)


def pack_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m,) uint64 keys of the undirected edges between robot ids a and b ((m,) int64)."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    if lo.size and (lo.min() < 0 or hi.max() > MAX_ID):
        raise ConfigError(f"robot ids must be in 0..{MAX_ID}")
    return (lo.astype(np.uint64) << _SHIFT) | hi.astype(np.uint64)


class EdgeStore:
    """Latest range, std and time of each edge. keys: (m,) uint64 sorted; range_m, std_m:
    (m,) float64; t_ns: (m,) int64, all in key order."""

    def __init__(self) -> None:
        self.keys = np.empty(0, dtype=np.uint64)
        self.range_m = np.empty(0)
        self.std_m = np.empty(0)
        self.t_ns = np.empty(0, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.keys.size)

    @property
    def a(self) -> np.ndarray:
        """(m,) int64 smaller robot id of each edge."""
        return (self.keys >> _SHIFT).astype(np.int64)

    @property
    def b(self) -> np.ndarray:
        """(m,) int64 larger robot id of each edge."""
        return (self.keys & _LOW).astype(np.int64)

    def update(
        self, a: np.ndarray, b: np.ndarray, range_m: np.ndarray, std_m: np.ndarray, t_ns: np.ndarray
    ) -> None:
        """Keep each report (arrays (k,), in arrival order) that is its edge's latest."""
        if a.size == 0:
            return
        keys = pack_keys(a, b)
        order = np.lexsort((np.arange(keys.size), t_ns, keys))  # by key, then time, then arrival
        ks = keys[order]
        last = np.flatnonzero(np.append(ks[1:] != ks[:-1], True))
        win = order[last]
        wk = keys[win]
        pos = np.searchsorted(self.keys, wk)
        found = pos < self.keys.size
        found[found] = self.keys[pos[found]] == wk[found]
        old = pos[found]
        newer = t_ns[win[found]] >= self.t_ns[old]
        upd, src = old[newer], win[found][newer]
        self.range_m[upd] = range_m[src]
        self.std_m[upd] = std_m[src]
        self.t_ns[upd] = t_ns[src]
        if not found.all():
            fresh, at = win[~found], pos[~found]
            self.keys = np.insert(self.keys, at, wk[~found])
            self.range_m = np.insert(self.range_m, at, range_m[fresh])
            self.std_m = np.insert(self.std_m, at, std_m[fresh])
            self.t_ns = np.insert(self.t_ns, at, t_ns[fresh])

    def keep(self, mask: np.ndarray) -> int:
        """Keep only the edges where mask ((m,) bool) is True; returns how many went."""
        gone = int(mask.size - np.count_nonzero(mask))
        if gone:
            self.keys = self.keys[mask]
            self.range_m = self.range_m[mask]
            self.std_m = self.std_m[mask]
            self.t_ns = self.t_ns[mask]
        return gone

    def drop_older(self, cutoff_ns: int) -> int:
        """Drop edges last heard before cutoff_ns; returns how many were dropped."""
        return self.keep(self.t_ns >= cutoff_ns)

    def drop_robot(self, robot_id: int) -> int:
        """Drop every edge of robot_id; returns how many were dropped."""
        return self.keep((self.a != robot_id) & (self.b != robot_id))
