"""dcl-mds's start choice (`dcl_gcs.dcl_mds`, step 2): keep the settled robots' warm
start, and let only the regions around the unsettled ones take the DV start where that
lowers their summed local cost (`restart_regions`).

A service's ticks test the same regions again and again: in a 10,000-robot swarm a few
hundred robots stay unsettled (robots whose ranges disagree, not folds the DV start would
mend), and each tick flooded the swarm and summed their costs to refuse them again. A
`RestartMemo` (one per `Localizer`, passed by the engine) remembers the regions refused:
a region is tested again once its robots or the terms touching them change (a robot
settles or unsettles, an edge comes or goes) or RETEST_EVERY solves after its refusal, and
the DV start of an unchanged ground edge set is kept for as many solves. A full solve
(no memo) tests every region, as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from dcl_gcs import settle
from dcl_gcs.dcl_mds_topology import Topology, costs_on, local_costs
from dcl_gcs.errors import ConfigError

REGIONAL_FRACTION = 0.5  # at most this fraction unsettled: restart only their regions
RETEST_EVERY = 20  # solves (one second of 10 Hz ticks in chunks of 10) a refusal stands


@dataclass
class RestartMemo:
    """What one engine's dcl-mds solves remember between calls (`restart_regions`).

    solves: solves counted so far; refused: region key -> the solve it was refused at;
    dv_m: the kept DV start (n, 2), dv_key: its ground edge set, dv_at: the solve it was
    computed at."""

    solves: int = 0
    refused: dict[int, int] = field(default_factory=dict)
    dv_m: np.ndarray | None = None
    dv_key: bytes = b""
    dv_at: int = 0

    def due(self, keys: np.ndarray) -> np.ndarray:
        """(r,) True for each region key (r,) not refused in the last RETEST_EVERY solves."""
        never = self.solves - RETEST_EVERY
        return np.array([self.refused.get(k, never) <= never for k in keys.tolist()], bool)

    def refuse(self, keys: np.ndarray) -> None:
        """Remember the region keys (r',) as refused now; forget refusals that expired."""
        never = self.solves - RETEST_EVERY
        self.refused = {k: at for k, at in self.refused.items() if at > never}
        self.refused.update(dict.fromkeys(keys.tolist(), self.solves))

    def dv_start(self, top: Topology) -> np.ndarray:
        """(n, 2) `top.dv_start`, or the one kept for the same ground edge set (ranges may
        differ by their noise) computed less than RETEST_EVERY solves ago."""
        key = top.ground_i.tobytes() + top.ground_j.tobytes() + f"{top.n_nodes} {top.uav}".encode()
        fresh = self.solves - self.dv_at >= RETEST_EVERY
        if self.dv_m is None or key != self.dv_key or fresh:
            self.dv_m, self.dv_key, self.dv_at = top.dv_start, key, self.solves
        return self.dv_m


def is_settled(top: Topology, x_m: np.ndarray) -> bool:
    """True if x_m (n, 2) needs no DV restart (`dcl_gcs.settle`, over the 2-hop hinge
    pairs; the same rule as `central`).

    Distributed: each robot sends the UAV its summed squared range residual and its
    closest hinge distance (2 floats, in place of its local cost); the UAV decides and
    broadcasts one bit."""
    return settle.is_settled(
        x_m, top.range_i, top.range_j, top.range_z, top.hinge_i, top.hinge_j, top.radius_m
    )


def unsettled(top: Topology, x_m: np.ndarray) -> np.ndarray:
    """(n,) True for each robot that fails the settled test on its own terms
    (`settle.unsettled_nodes`: its ranges and its 2-hop hinge pairs). Distributed: each
    robot tests itself; no message at all."""
    return settle_state(top, x_m)[0]


def settle_state(top: Topology, x_m: np.ndarray) -> tuple[np.ndarray, bool]:
    """(`unsettled`, `is_settled`) of x_m (n, 2), from one pass."""
    return settle.settle_state(
        x_m, top.range_i, top.range_j, top.range_z, top.hinge_i, top.hinge_j, top.radius_m, True
    )


def start_point(top: Topology, x0_m: np.ndarray, memo: RestartMemo | None = None) -> np.ndarray:
    """(n, 2): x0_m where its robots are settled (no DV floods at all when all are); else
    the DV start where it is cheaper.

    With at most REGIONAL_FRACTION of the robots unsettled (`unsettled`), only the regions
    they make (each unsettled robot and its ground neighbours, by connected component) may
    take the DV start, aligned to x0_m on the settled robots, each where its robots' summed
    local cost says it is better: a settled swarm keeps its frame and a robot that joins
    it or folds restarts alone. Otherwise (a cold start), the whole swarm takes x0_m or
    the DV start, whichever the summed local cost says is better (distances only, so the
    frames need not agree). memo: skip the regions refused while unchanged (module doc)."""
    return start(top, x0_m, memo)[0]


def start(
    top: Topology, x0_m: np.ndarray, memo: RestartMemo | None = None
) -> tuple[np.ndarray, bool]:
    """`start_point` and whether it is settled (`is_settled`); counts one solve in memo."""
    x0 = np.asarray(x0_m, dtype=float)
    if x0.shape != (top.n_nodes, 2):
        raise ConfigError(f"start estimate must be ({top.n_nodes}, 2), got {x0.shape}")
    try:
        return _start(top, x0, memo)
    finally:
        if memo is not None:
            memo.solves += 1


def _start(top: Topology, x0: np.ndarray, memo: RestartMemo | None) -> tuple[np.ndarray, bool]:
    if not np.isfinite(x0).all():
        x = np.asarray(top.dv_start.copy())
    else:
        bad, settled = settle_state(top, x0)
        if not bad.any():  # every robot settled (so is the swarm: `settled` says it too)
            return x0.copy(), settled
        if bad.mean() > REGIONAL_FRACTION:
            x = settle.choose_start(
                x0,
                lambda x: settled,
                lambda: top.dv_start.copy(),
                lambda x: float(np.sum(local_costs(top, x))),  # pairwise: fixed order
            )
        else:
            x = restart_regions(top, x0, bad, memo)
        if np.array_equal(x, x0):
            return x, settled
    return x, is_settled(top, x)


def restart_regions(
    top: Topology, x0_m: np.ndarray, bad: np.ndarray, memo: RestartMemo | None = None
) -> np.ndarray:
    """(n, 2): x0_m (n, 2) with each region around the unsettled robots bad (n,) moved to
    the DV start (aligned to x0_m on the settled robots) if that lowers the region's
    summed local cost. A region: a connected component of the unsettled robots and their
    ground neighbours; its robots sum their costs and agree on one bit. memo: test only the
    regions it has not refused unchanged (`RestartMemo.due`), and remember the refusals."""
    n = top.n_nodes
    gi, gj = top.ground_i, top.ground_j
    grown = bad.copy()
    grown[gj[bad[gi]]] = True
    grown[gi[bad[gj]]] = True
    members = np.flatnonzero(grown)
    at = np.full(n, -1)
    at[members] = np.arange(members.size)
    inside = grown[gi] & grown[gj]
    sub = sp.csr_matrix(
        (np.ones(int(inside.sum())), (at[gi[inside]], at[gj[inside]])),
        shape=(members.size, members.size),
    )
    n_regions, label = connected_components(sub, directed=False)
    ti, tj, *_ = top.terms
    keys = None
    if memo is None:
        touching = np.flatnonzero(grown[ti] | grown[tj])  # the terms the regions' costs sum
        tested = members
        dv_m = top.dv_start
    else:
        keys = region_keys(top, members, label, n_regions)
        due = memo.due(keys)
        if not due.any():
            return x0_m.copy()
        tested = members[due[label]]
        mark = np.zeros(n, dtype=bool)
        mark[tested] = True
        touching = np.flatnonzero(mark[ti] | mark[tj])
        dv_m = memo.dv_start(top)
    dv = _align_on(dv_m, x0_m, ~bad)
    mixed = x0_m.copy()
    mixed[tested] = dv[tested]
    # a robot's cost sums the terms touching it in the same order, tested alone or not
    now = np.bincount(label, costs_on(top, x0_m, touching)[members], n_regions)
    then = np.bincount(label, costs_on(top, mixed, touching)[members], n_regions)
    better = then < now
    if keys is not None and memo is not None:
        better &= due
        memo.refuse(keys[due & ~better])
    take = members[better[label]]
    out = x0_m.copy()
    out[take] = dv[take]
    return out


def region_keys(
    top: Topology, members: np.ndarray, label: np.ndarray, n_regions: int
) -> np.ndarray:
    """(n_regions,) a 64-bit key of each region: its robots (members (g,), by region label
    (g,)) and the terms touching them (index pairs and kind, not their ranges). Equal keys:
    the same robots and the same terms, but for a 64-bit hash collision."""
    n = top.n_nodes
    ti, tj, _, _, k = top.terms
    region = np.full(n, -1)
    region[members] = label
    key = np.zeros(n_regions, dtype=np.uint64)
    np.add.at(key, label, _mix(members.astype(np.uint64)))
    terms = np.flatnonzero((region[ti] >= 0) | (region[tj] >= 0))
    ti, tj = ti[terms], tj[terms]
    kind = (terms >= k).astype(np.uint64)
    pair = _mix((ti.astype(np.uint64) * np.uint64(n) + tj.astype(np.uint64)) * np.uint64(2) + kind)
    ri, rj = region[ti], region[tj]
    on_i = ri >= 0
    np.add.at(key, ri[on_i], pair[on_i])
    on_j = (rj >= 0) & (rj != ri)
    np.add.at(key, rj[on_j], pair[on_j])
    return _mix(key)


def _mix(v: np.ndarray) -> np.ndarray:
    """(m,) uint64 splitmix64 finalizer of v (m,) uint64 (wraps mod 2^64)."""
    z = v + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return np.asarray(z ^ (z >> np.uint64(31)))


def _align_on(x_m: np.ndarray, ref_m: np.ndarray, on: np.ndarray) -> np.ndarray:
    """(n, 2): x_m (n, 2) moved by the rigid motion (reflection allowed) that best fits its
    rows `on` (n,) to ref_m's (orthogonal Procrustes; the UAV gathers 6 sums)."""
    a, b = x_m[on], ref_m[on]
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ma).T @ (b - mb))
    return np.asarray((x_m - ma) @ (u @ vt) + mb)
