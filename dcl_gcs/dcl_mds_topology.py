"""dcl-mds's problem by role (`Topology`: ground, range and hinge terms), the sparse
structure kept while a service's edges stand, and each robot's local cost on it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from dcl_gcs.solver import Problem

HINGE_WEIGHT = 1.0


@dataclass(frozen=True)
class Topology:
    """The problem's edges by role. ground: (g,) pairs measured by robots within R (the UAV's
    unit-disk edges included); emitter: the UAV's long edges; hinge: 2-hop non-neighbours."""

    n_nodes: int
    ground_i: np.ndarray
    ground_j: np.ndarray
    ground_z: np.ndarray
    range_i: np.ndarray
    range_j: np.ndarray
    range_z: np.ndarray
    hinge_i: np.ndarray
    hinge_j: np.ndarray
    radius_m: float
    uav: int | None

    @cached_property
    def ground_adj(self) -> sp.csr_matrix:
        """(n, n) 0/1 adjacency of the ground graph."""
        return _kept("ground_adj", self.n_nodes, self.ground_i, self.ground_j, _adjacency)

    @cached_property
    def terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """All stress terms: (i, j, target, weight) arrays and the count of range terms."""
        k = self.range_i.size
        i = np.concatenate([self.range_i, self.hinge_i])
        j = np.concatenate([self.range_j, self.hinge_j])
        t = np.concatenate([self.range_z, np.full(self.hinge_i.size, self.radius_m)])
        w = np.concatenate([np.ones(k), np.full(self.hinge_i.size, HINGE_WEIGHT)])
        return i, j, t, w, k

    @cached_property
    def incidence(self) -> sp.csr_matrix:
        """(n, terms) +1 at i, -1 at j."""
        i, j, _, _, _ = self.terms
        return _kept("incidence", self.n_nodes, i, j, _incidence)

    @cached_property
    def incidence_abs(self) -> sp.csr_matrix:
        i, j, _, _, _ = self.terms
        return _kept("incidence_abs", self.n_nodes, i, j, _incidence_abs)

    @cached_property
    def range_incidence(self) -> sp.csr_matrix:
        """(n, k) +1 at i, -1 at j of the range terms only."""
        return _kept("range_incidence", self.n_nodes, self.range_i, self.range_j, _incidence)

    @cached_property
    def range_incidence_abs(self) -> sp.csr_matrix:
        return _kept("range_abs", self.n_nodes, self.range_i, self.range_j, _incidence_abs)

    @cached_property
    def range_degree(self) -> np.ndarray:
        """(n,) each robot's count of range terms (its plain stress weight)."""
        ends = np.concatenate([self.range_i, self.range_j])
        return np.bincount(ends, minlength=self.n_nodes).astype(float)

    @cached_property
    def dv_start(self) -> np.ndarray:
        """`dv_start(self)`, computed once: an engine tick solves its one Problem in chunks,
        and each unsettled chunk asks for the same DV start (its floods are most of a
        10,000-robot tick). Never written to: callers take a copy."""
        from dcl_gcs.dcl_mds_dv import dv_start

        return dv_start(self)


# sparse structure by (name, n, i, j): a service's ticks keep their edges while the ranges
# change, and building these is a tenth of a 10,000-robot tick. Never written to.
_structure: dict[str, tuple[bytes, sp.csr_matrix]] = {}


def _kept(
    name: str,
    n: int,
    i: np.ndarray,
    j: np.ndarray,
    build: Callable[[int, np.ndarray, np.ndarray], sp.csr_matrix],
) -> sp.csr_matrix:
    """build(n, i, j), or the matrix last built for the same name, n, i and j (a cache:
    the same bits either way)."""
    key = f"{n} {i.dtype} {j.dtype} {i.size}".encode() + i.tobytes() + j.tobytes()
    hit = _structure.get(name)
    if hit is not None and hit[0] == key:
        return hit[1]
    out = build(n, i, j)
    _structure[name] = (key, out)
    return out


def _adjacency(n: int, i: np.ndarray, j: np.ndarray) -> sp.csr_matrix:
    ones = np.ones(2 * i.size)
    return sp.csr_matrix((ones, (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))


def _incidence(n: int, i: np.ndarray, j: np.ndarray) -> sp.csr_matrix:
    m = i.size
    cols = np.arange(m)
    data = np.concatenate([np.ones(m), -np.ones(m)])
    return sp.csr_matrix(
        (data, (np.concatenate([i, j]), np.concatenate([cols, cols]))), shape=(n, m)
    )


def _incidence_abs(n: int, i: np.ndarray, j: np.ndarray) -> sp.csr_matrix:
    inc = _incidence(n, i, j)
    inc.data = np.abs(inc.data)
    return inc


def topology(p: Problem) -> Topology:
    """Split a dcl-mds Problem (direct edges, the UAV's edges, S1 pairs) into roles."""
    direct = ~p.gated
    emit = p.emitter_edge if p.emitter_edge is not None else direct & (p.target_m > p.radius_m)
    emit = np.asarray(emit, dtype=bool) & direct
    ground = direct & ~emit
    uav: int | None = None
    if emit.any():
        counts = np.bincount(np.concatenate([p.edge_i[emit], p.edge_j[emit]]), minlength=p.n_nodes)
        uav = int(np.argmax(counts))
    return Topology(
        n_nodes=p.n_nodes,
        ground_i=p.edge_i[ground],
        ground_j=p.edge_j[ground],
        ground_z=p.target_m[ground],
        range_i=p.edge_i[direct],
        range_j=p.edge_j[direct],
        range_z=p.target_m[direct],
        hinge_i=p.edge_i[p.gated],
        hinge_j=p.edge_j[p.gated],
        radius_m=p.radius_m,
        uav=uav,
    )


# -- each robot's cost --------------------------------------------------------------------
def lengths(x: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(m,) |x_j - x_i| of x (n, 2) over the pairs i, j (m,): the bits of
    `np.linalg.norm(x[j] - x[i], axis=1)` without its (m, 2) gathers and row reduction."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    return np.asarray(np.sqrt(dx * dx + dy * dy))


def range_residuals(top: Topology, x: np.ndarray) -> np.ndarray:
    """(k,) |x_j - x_i| - z of x (n, 2) over the range terms."""
    return np.asarray(lengths(x, top.range_i, top.range_j) - top.range_z)


def range_rms(top: Topology, x: np.ndarray) -> float:
    """The RMS range residual of x (n, 2): `solver.residual_rms` of the Problem (its
    measured edges are the range terms, in order: the same bits)."""
    if not top.range_i.size:
        return 0.0
    return float(np.sqrt(np.mean(range_residuals(top, x) ** 2)))


def residuals(top: Topology, x: np.ndarray) -> np.ndarray:
    """(terms,) weighted residuals: range terms d - z, hinge terms max(0, R - d)."""
    i, j, t, w, k = top.terms
    d = lengths(x, i, j)
    r = d - t
    r[k:] = np.minimum(r[k:], 0.0)
    return np.sqrt(w) * r


def local_costs(top: Topology, x: np.ndarray) -> np.ndarray:
    """(n,) each robot's cost: half the sum of its terms' squared residuals."""
    r = residuals(top, x)
    return 0.5 * (top.incidence_abs @ (r * r))


def costs_on(top: Topology, x: np.ndarray, terms: np.ndarray) -> np.ndarray:
    """(n,) `local_costs` of x (n, 2) summed over the given term indices (h',) only."""
    i, j, t, w, k = top.terms
    ii, jj = i[terms], j[terms]
    d = lengths(x, ii, jj)
    r = d - t[terms]
    hinge = terms >= k
    r[hinge] = np.minimum(r[hinge], 0.0)
    sq = w[terms] * r * r
    n = top.n_nodes
    return 0.5 * (np.bincount(ii, sq, n) + np.bincount(jj, sq, n))
