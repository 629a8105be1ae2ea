"""The sensing graph: measured direct edges, the UAV's edges and the S1 (shadow 1-hop) edges.

Edges are undirected and stored once, `i < j`, as parallel arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcl_gcs.scenario import Scenario


@dataclass(frozen=True)
class RangeGraph:
    """Measured ranges on undirected edges.

    edge_i, edge_j: (m,) int64 node indices, edge_i < edge_j.
    range_m: (m,) measured range of each edge (one measurement per pair, shared by both ends).
    via_emitter: (m,) bool, True for an edge that exists only because the UAV ranges to all.
    """

    n_nodes: int
    edge_i: np.ndarray
    edge_j: np.ndarray
    range_m: np.ndarray
    via_emitter: np.ndarray

    @property
    def n_edges(self) -> int:
        return int(self.edge_i.shape[0])

    def ground(self) -> RangeGraph:
        """The graph without the UAV's long edges (its unit-disk edges stay)."""
        keep = ~self.via_emitter
        return RangeGraph(
            self.n_nodes,
            self.edge_i[keep],
            self.edge_j[keep],
            self.range_m[keep],
            self.via_emitter[keep],
        )


def unit_disk_pairs(truth_m: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) arrays of all pairs i < j with |p_i - p_j| <= R.  truth_m: (n, 2)."""
    n = truth_m.shape[0]
    i, j = np.triu_indices(n, k=1)
    dist = np.linalg.norm(truth_m[i] - truth_m[j], axis=1)
    keep = dist <= radius_m
    return i[keep].astype(np.int64), j[keep].astype(np.int64)


def measure(scenario: Scenario, with_emitter: bool) -> RangeGraph:
    """Draw the measured graph of a scenario.

    Noise model (left open by the paper): each unordered pair gets one Gaussian draw,
    z = |p_i - p_j| + N(0, sigma^2), clipped at 0, shared by both ends. Every pair's draw
    is taken whether or not the pair is an edge, so adding the UAV's edges does not shift
    the noise of the ground edges: all four methods see the same ground measurements.
    """
    truth = scenario.truth_m
    n = scenario.n_nodes
    iu, ju = np.triu_indices(n, k=1)
    true_d = np.linalg.norm(truth[iu] - truth[ju], axis=1)
    noise = scenario.rng("noise").normal(0.0, 1.0, size=true_d.shape) * scenario.noise_std_m
    z = np.maximum(true_d + noise, 0.0)
    in_disk = true_d <= scenario.radius_m
    via_e = np.zeros_like(in_disk)
    if with_emitter and scenario.emitter is not None:
        e = scenario.emitter
        via_e = ((iu == e) | (ju == e)) & ~in_disk
    keep = in_disk | via_e
    return RangeGraph(
        n_nodes=n,
        edge_i=iu[keep].astype(np.int64),
        edge_j=ju[keep].astype(np.int64),
        range_m=z[keep],
        via_emitter=via_e[keep],
    )


@dataclass(frozen=True)
class S1Edges:
    """Shadow 1-hop edges (i, k) not in E that share a neighbour j.

    edge_i, edge_k: (s,) int64, edge_i < edge_k.
    via: (s,) int64, the neighbour j whose ranges gave zhat.
    zhat_m: (s,) the paper's estimate ((z_ij + z_jk) + sqrt(z_ij^2 + z_jk^2)) / 2.
    """

    edge_i: np.ndarray
    edge_k: np.ndarray
    via: np.ndarray
    zhat_m: np.ndarray

    @property
    def n_edges(self) -> int:
        return int(self.edge_i.shape[0])


def zhat(z_ij: np.ndarray, z_jk: np.ndarray) -> np.ndarray:
    """The paper's S1 range estimate: the mean of its upper and "lower" bounds."""
    return 0.5 * ((z_ij + z_jk) + np.sqrt(z_ij * z_ij + z_jk * z_jk))


def s1_edges(graph: RangeGraph) -> S1Edges:
    """All S1 edges of the ground graph (the UAV's long edges are not used as a hop).

    Choices the paper leaves open, made here:
    - Several common neighbours j may give a zhat for the same (i, k); we keep the smallest.
      Every j bounds the true distance by z_ij + z_jk, so the tightest triangle wins.
    - Hops through the UAV's range-to-everyone edges would make every pair an S1 pair with
      a zhat about twice too long; only ground edges (and the UAV's own unit-disk edges)
      are hops, as in Alg. 1's `k in N_j \\ N_i` over the sensing graph.
    """
    g = graph.ground()
    n = g.n_nodes
    if g.n_edges == 0:
        empty = np.empty(0, dtype=np.int64)
        return S1Edges(empty, empty, empty, np.empty(0))
    # Directed adjacency lists as arrays: for each ordered (a, b) with a range.
    src = np.concatenate([g.edge_i, g.edge_j])
    dst = np.concatenate([g.edge_j, g.edge_i])
    rng_ = np.concatenate([g.range_m, g.range_m])
    order = np.lexsort((dst, src))
    src, dst, rng_ = src[order], dst[order], rng_[order]
    starts = np.searchsorted(src, np.arange(n + 1))
    # Two-hop paths i - j - k: for every j, all pairs of its neighbours.
    ii, kk, jj, zz = [], [], [], []
    for j in range(n):
        lo, hi = starts[j], starts[j + 1]
        nb = dst[lo:hi]
        if nb.size < 2:
            continue
        a, b = np.triu_indices(nb.size, k=1)
        ii.append(nb[a])
        kk.append(nb[b])
        jj.append(np.full(a.size, j, dtype=np.int64))
        zz.append(zhat(rng_[lo:hi][a], rng_[lo:hi][b]))
    if not ii:
        empty = np.empty(0, dtype=np.int64)
        return S1Edges(empty, empty, empty, np.empty(0))
    pi, pk = np.concatenate(ii), np.concatenate(kk)
    lo_, hi_ = np.minimum(pi, pk), np.maximum(pi, pk)
    pj, pz = np.concatenate(jj), np.concatenate(zz)
    # Drop pairs that are direct edges.
    direct = set(zip(g.edge_i.tolist(), g.edge_j.tolist(), strict=True))
    key = lo_ * n + hi_
    direct_keys = np.fromiter((a * n + b for a, b in direct), dtype=np.int64, count=len(direct))
    not_direct = ~np.isin(key, direct_keys)
    key, lo_, hi_, pj, pz = (
        key[not_direct],
        lo_[not_direct],
        hi_[not_direct],
        pj[not_direct],
        pz[not_direct],
    )
    # Per pair keep the smallest zhat (ties: smallest j).
    order = np.lexsort((pj, pz, key))
    key, lo_, hi_, pj, pz = key[order], lo_[order], hi_[order], pj[order], pz[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    return S1Edges(lo_[first], hi_[first], pj[first], pz[first])
