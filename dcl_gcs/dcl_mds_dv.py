"""dcl-mds's distributed start: DV-distance (Niculescu & Nath 2003) with the UAV as the
first anchor, from Bellman-Ford floods over the ground graph (`dcl_gcs.dcl_mds`, step 1)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

if TYPE_CHECKING:
    from dcl_gcs.dcl_mds_topology import Topology

_EPS = 1e-12


def flood_distances(top: Topology, sources: list[int]) -> tuple[np.ndarray, int]:
    """Bellman-Ford over the ground graph, as the robots run it: (n, len(sources)) path
    lengths (inf if unreachable) and the number of rounds until nothing changed.

    The robots' fixed point is the shortest path length, so it is computed here by
    Dijkstra (the same sums along the same paths: the same bits) rather than round by
    round (a hundred rounds over every arc at 10,000 robots); the rounds are the depth of
    the shortest-path tree, plus the round that changes nothing."""
    n = top.n_nodes
    if top.ground_i.size == 0:
        d = np.full((n, len(sources)), np.inf)
        d[sources, np.arange(len(sources))] = 0.0
        return d, 0
    dist, pred = dijkstra(_weighted(top), directed=False, indices=sources, return_predecessors=True)
    # hops back to the source by pointer doubling (log2 of the depth passes)
    rows = np.arange(len(sources))[:, None]
    up = np.where(pred >= 0, pred, np.arange(n)[None, :])
    depth = (pred >= 0).astype(np.int64)
    while True:
        further = depth[rows, up]
        if not further.any():
            break
        depth = depth + further
        up = up[rows, up]
    return np.asarray(dist.T.copy()), int(depth.max()) + 1


def flood_paths(top: Topology, source: int) -> np.ndarray:
    """(n,) the path lengths of `flood_distances(top, [source])` (the same bits), without
    the rounds (no shortest-path tree, no pointer doubling): what the DV start uses."""
    if top.ground_i.size == 0:
        d = np.full(top.n_nodes, np.inf)
        d[source] = 0.0
        return d
    return np.asarray(dijkstra(_weighted(top), directed=False, indices=source))


def _weighted(top: Topology) -> sp.csr_matrix:
    """(n, n) the ground graph weighted by its ranges (one direction per edge)."""
    n = top.n_nodes
    return sp.csr_matrix((top.ground_z, (top.ground_i, top.ground_j)), shape=(n, n))


def uav_ranges(top: Topology, origin: int, paths_m: np.ndarray | None = None) -> np.ndarray:
    """(n,) each robot's range to the origin node: measured where it has one, else a path
    (paths_m (n,): the origin's flood, when already done)."""
    r = (flood_paths(top, origin) if paths_m is None else paths_m).copy()
    touch_i = top.range_i == origin
    touch_j = top.range_j == origin
    r[top.range_j[touch_i]] = top.range_z[touch_i]
    r[top.range_i[touch_j]] = top.range_z[touch_j]
    r[origin] = 0.0
    finite = np.isfinite(r)
    return np.where(finite, r, 2.0 * float(r[finite].max()) if finite.any() else 1.0)


def dv_start(top: Topology) -> np.ndarray:
    """(n, 2) DV-distance start in the UAV frame (UAV at the origin)."""
    n = top.n_nodes
    x = np.zeros((n, 2))
    if n < 2:
        return x
    u = top.uav if top.uav is not None else 0
    to_u = flood_paths(top, u)  # one flood serves both (per source: same bits)
    r = uav_ranges(top, u, to_u)
    r_others = r.copy()
    r_others[u] = -1.0
    l1 = int(np.argmax(r_others))
    to_1 = flood_paths(top, l1)
    ok = np.isfinite(to_u) & (to_u > _EPS)
    c = float(r[ok].sum() / to_u[ok].sum()) if ok.any() else 1.0
    d1 = np.minimum(c * to_1, r + r[l1])
    far = np.minimum(r, d1)
    far[[u, l1]] = -1.0
    l2 = int(np.argmax(far))
    to_2 = flood_paths(top, l2)
    d2 = np.minimum(c * to_2, r + r[l2])
    r1 = max(float(r[l1]), _EPS)
    a, b = float(r[l2]), float(d1[l2])
    x2 = (r1 * r1 + a * a - b * b) / (2.0 * r1)
    y2 = float(np.sqrt(max(a * a - x2 * x2, 0.0)))
    rhs1 = 0.5 * (r1 * r1 + r * r - d1 * d1)
    if y2 > 1e-6 * r1:
        rhs2 = 0.5 * (x2 * x2 + y2 * y2 + r * r - d2 * d2)
        x[:, 0] = rhs1 / r1
        x[:, 1] = (rhs2 - x2 * x[:, 0]) / y2
    else:  # the anchors are collinear: only the side of the x axis is lost
        x[:, 0] = rhs1 / r1
        x[:, 1] = np.sqrt(np.maximum(r * r - x[:, 0] ** 2, 0.0))
    norm = np.linalg.norm(x, axis=1)
    on = norm > _EPS
    x[on] *= (r[on] / norm[on])[:, None]
    x[u] = 0.0
    return x
