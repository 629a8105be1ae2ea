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
    """(i, j) arrays of all pairs i < j with |p_i - p_j| <= R, sorted by (i, j).

    truth_m: (n, 2). A k-d tree keeps this O(n log n) for large swarms.
    """
    from scipy.spatial import cKDTree  # here, so that importing the registry stays cheap

    pairs = cKDTree(truth_m).query_pairs(radius_m, output_type="ndarray").astype(np.int64)
    if pairs.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty
    pairs.sort(axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order, 0], pairs[order, 1]


def measure(scenario: Scenario, with_emitter: bool) -> RangeGraph:
    """Draw the measured graph of a scenario.

    Noise model (left open by the paper): each measured pair gets one Gaussian draw,
    z = |p_i - p_j| + N(0, sigma^2), clipped at 0, shared by both ends. Ground edges and
    the UAV's long edges draw from separate streams, so adding the UAV does not shift the
    noise of the ground edges: all four methods see the same ground measurements.
    With an error model (`scenario.errors`), each pair draws its error from the model
    instead (from streams of their own), and a pair whose range the model drops (NaN) is
    not measured.
    """
    if scenario.errors is not None:
        return _measure_with_model(scenario, with_emitter)
    truth = scenario.truth_m
    i, j, via = _pairs(scenario, with_emitter)
    n_uav = int(via.sum())  # the UAV's pairs come after the ground pairs
    noise = np.concatenate(
        [
            scenario.rng("noise").normal(0.0, 1.0, size=i.size - n_uav),
            scenario.rng("noise-uav").normal(0.0, 1.0, size=n_uav) if n_uav else np.empty(0),
        ]
    )
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    true_d = np.linalg.norm(truth[i] - truth[j], axis=1)
    z = np.maximum(true_d + noise[order] * scenario.noise_std_m, 0.0)
    return RangeGraph(scenario.n_nodes, i, j, z, via[order])


def _pairs(scenario: Scenario, with_emitter: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, via_emitter) of every pair the scenario measures, ground pairs first."""
    gi, gj = unit_disk_pairs(scenario.truth_m, scenario.radius_m)
    ei, ej = [gi], [gj]
    via = [np.zeros(gi.size, dtype=bool)]
    if with_emitter and scenario.emitter is not None:
        e = scenario.emitter
        near = np.concatenate([gj[gi == e], gi[gj == e]])
        others = np.setdiff1d(np.arange(scenario.n_nodes), np.append(near, e))
        ei.append(np.minimum(others, e))
        ej.append(np.maximum(others, e))
        via.append(np.ones(others.size, dtype=bool))
    return np.concatenate(ei), np.concatenate(ej), np.concatenate(via)


def _measure_with_model(scenario: Scenario, with_emitter: bool) -> RangeGraph:
    model = scenario.errors
    if model is None:
        raise ValueError("no error model")
    i, j, via = _pairs(scenario, with_emitter)
    true_d = np.linalg.norm(scenario.truth_m[i] - scenario.truth_m[j], axis=1)
    err = np.empty(i.size)
    err[~via] = model.draw(true_d[~via], scenario.rng("err-ground"))
    err[via] = model.draw(true_d[via], scenario.rng("err-uav"))
    keep = np.isfinite(err)
    i, j, via, z = i[keep], j[keep], via[keep], np.maximum(true_d[keep] + err[keep], 0.0)
    order = np.lexsort((j, i))
    return RangeGraph(scenario.n_nodes, i[order], j[order], z[order], via[order])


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
    hop_a, hop_b, lo_, hi_, pj, key = _two_hop_paths(g)
    if key.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return S1Edges(empty, empty, empty, np.empty(0))
    pz = zhat(g.range_m[hop_a], g.range_m[hop_b])
    # Per pair keep the smallest zhat (ties: smallest j).
    order = np.lexsort((pj, pz, key))
    key, lo_, hi_, pj, pz = key[order], lo_[order], hi_[order], pj[order], pz[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    return S1Edges(lo_[first], hi_[first], pj[first], pz[first])


def _two_hop_paths(g: RangeGraph) -> tuple[np.ndarray, ...]:
    """Every two-hop path i - j - k of the ground graph g with i < k whose ends are not a
    direct edge: (hop_a, hop_b, i, k, j, key), each (p,): the ground edges of its two hops
    (indices into g's edges), its ends, its middle, and the pair's key i * n + k."""
    n, m = g.n_nodes, g.n_edges
    # Directed edges (middle j -> end), grouped by j; und: each one's ground edge.
    mid = np.concatenate([g.edge_i, g.edge_j])
    end = np.concatenate([g.edge_j, g.edge_i])
    und = np.concatenate([np.arange(m), np.arange(m)])
    order = np.lexsort((end, mid))
    mid, end, und = mid[order], end[order], und[order]
    starts = np.searchsorted(mid, np.arange(n + 1))
    # Pair each directed edge with each edge of the same middle j.
    rep = np.diff(starts)[mid]
    e1 = np.repeat(np.arange(mid.size), rep)
    e2 = starts[mid[e1]] + (np.arange(e1.size) - np.repeat(np.cumsum(rep) - rep, rep))
    keep = end[e1] < end[e2]
    e1, e2 = e1[keep], e2[keep]
    key = end[e1] * n + end[e2]
    indirect = ~np.isin(key, g.edge_i * n + g.edge_j)
    e1, e2 = e1[indirect], e2[indirect]
    return und[e1], und[e2], end[e1], end[e2], mid[e1], key[indirect]


@dataclass(frozen=True)
class S1Plan:
    """What the S1 edges of a ground topology are made of, reusable while it stands.

    edge_i, edge_j: (m,) the ground edges it was made for (the topology's key).
    hop_a, hop_b: (p,) indices into those edges of the two hops of every two-hop path,
    paths grouped by S1 pair and by middle node within a pair. via: (p,) each path's middle
    node. starts: (s,) first path of each pair. pair_i, pair_k: (s,) the pairs, i < k.
    """

    n_nodes: int
    edge_i: np.ndarray
    edge_j: np.ndarray
    hop_a: np.ndarray
    hop_b: np.ndarray
    via: np.ndarray
    starts: np.ndarray
    pair_i: np.ndarray
    pair_k: np.ndarray

    def fits(self, ground: RangeGraph) -> bool:
        """Whether `ground` has the topology this plan was made for."""
        return (
            ground.n_nodes == self.n_nodes
            and np.array_equal(ground.edge_i, self.edge_i)
            and np.array_equal(ground.edge_j, self.edge_j)
        )


def s1_plan(graph: RangeGraph) -> S1Plan:
    """The two-hop paths of `graph`'s ground edges, grouped by S1 pair (see `s1_edges`)."""
    g = graph.ground()
    empty = np.empty(0, dtype=np.int64)
    hop_a, hop_b, lo_, hi_, pj, key = _two_hop_paths(g)
    order = np.lexsort((pj, key))
    hop_a, hop_b, lo_, hi_, pj, key = (v[order] for v in (hop_a, hop_b, lo_, hi_, pj, key))
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    group = np.flatnonzero(first) if key.size else empty
    return S1Plan(
        n_nodes=g.n_nodes,
        edge_i=g.edge_i.copy(),
        edge_j=g.edge_j.copy(),
        hop_a=hop_a,
        hop_b=hop_b,
        via=pj,
        starts=group,
        pair_i=lo_[group] if key.size else empty,
        pair_k=hi_[group] if key.size else empty,
    )


def s1_from_plan(plan: S1Plan, graph: RangeGraph) -> S1Edges:
    """The S1 edges of `graph` (whose ground topology `plan` fits), equal to
    `s1_edges(graph)`: per pair the smallest zhat, ties to the smallest middle node."""
    z = graph.ground().range_m
    if plan.starts.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return S1Edges(empty, empty, empty, np.empty(0))
    pz = zhat(z[plan.hop_a], z[plan.hop_b])
    best = np.minimum.reduceat(pz, plan.starts)
    sizes = np.diff(np.append(plan.starts, pz.size))
    # the first path of each pair (smallest middle node) that reaches the pair's minimum
    cand = np.where(pz == np.repeat(best, sizes), np.arange(pz.size), pz.size)
    win = np.minimum.reduceat(cand, plan.starts)
    return S1Edges(plan.pair_i, plan.pair_k, plan.via[win], best)


class S1Cache:
    """S1 edges of a graph whose ground topology rarely changes: the two-hop paths are
    found again only when it did; otherwise only the zhat and each pair's best path are."""

    def __init__(self) -> None:
        self._plan: S1Plan | None = None
        self.rebuilds = 0

    def edges(self, graph: RangeGraph) -> S1Edges:
        ground = graph.ground()
        if self._plan is None or not self._plan.fits(ground):
            self._plan = s1_plan(graph)
            self.rebuilds += 1
        return s1_from_plan(self._plan, graph)
