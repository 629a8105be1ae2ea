"""`central`: the centralized reference, what a user with every range on one computer runs.

1. MDS-MAP initialisation (Shang et al. 2003): all-pairs shortest-path distances over the
   measured graph (the UAV's long edges included: a path through the UAV is still an upper
   bound of the true distance), then classical MDS (double centring, the top two
   eigenvectors). Pairs in different components get twice the largest finite distance.
2. Levenberg-Marquardt (`scipy.optimize.least_squares`) on the residuals
   `|x_i - x_j| - z_ij` of every measured edge, plus hinge residuals
   `HINGE_WEIGHT * max(0, R - |x_i - x_k|)` on every pair that is NOT an edge: the unit-disk
   graph says such a pair is farther apart than R, and the hinge pushes apart the pairs
   estimated closer. The hinge set is an active set (pairs within R of each other at the
   current estimate), refreshed between LM rounds, so the Jacobian stays sparse.

Warm start (the incremental engine): the MDS-MAP estimate is aligned (rigid Procrustes) to
`x0_m` and whichever of the two has the lower cost starts LM, so a converged estimate keeps
its frame tick after tick and a random start is replaced by MDS-MAP. `iterations` bounds the
function evaluations of LM (`max_nfev`) per call; None runs to convergence (at most
`cfg.iterations` evaluations per round, MAX_ROUNDS active-set rounds). Everything here is
deterministic (no random draws; LAPACK and MINPACK give the same bits for the same inputs).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares
from scipy.sparse.csgraph import shortest_path

from dcl_gcs.errors import ConfigError, DivergenceError
from dcl_gcs.metrics import align_rigid
from dcl_gcs.solver import Problem, SolverConfig, SolveResult, residual_rms

log = logging.getLogger(__name__)

HINGE_WEIGHT = 1.0
MAX_ROUNDS = 6
DENSE_MAX_NODES = 120  # above this the Jacobian is sparse and LM runs as scipy's "trf"
_EPS = 1e-12


def measured_edges(p: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, z_m) of the measured (ungated) edges, each (m,)."""
    keep = ~p.gated
    return p.edge_i[keep], p.edge_j[keep], p.target_m[keep]


def non_neighbour_pairs(p: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) arrays, a < b, of every pair with no measured edge (the hinge candidates)."""
    n = p.n_nodes
    i, j, _ = measured_edges(p)
    a, b = np.triu_indices(n, k=1)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = ~np.isin(a * n + b, lo * n + hi)
    return a[keep].astype(np.int64), b[keep].astype(np.int64)


def mds_map(p: Problem) -> np.ndarray:
    """(n, 2) MDS-MAP estimate: classical MDS of the shortest-path distances."""
    n = p.n_nodes
    if n == 0:
        return np.empty((0, 2))
    i, j, z = measured_edges(p)
    w = np.maximum(z, _EPS)  # csgraph drops explicit zeros
    adj = sp.csr_matrix((w, (i, j)), shape=(n, n))
    d = shortest_path(adj, method="D", directed=False)
    finite = np.isfinite(d)
    big = 2.0 * float(d[finite].max()) if finite.any() else 1.0
    d = np.where(finite, d, max(big, p.radius_m))
    sq = d * d
    centred = sq - sq.mean(axis=0) - sq.mean(axis=1)[:, None] + sq.mean()
    vals, vecs = np.linalg.eigh(-0.5 * centred)
    top = np.argsort(vals)[::-1][:2]
    coords = vecs[:, top] * np.sqrt(np.maximum(vals[top], 0.0))
    if coords.shape[1] < 2:
        coords = np.hstack([coords, np.zeros((n, 2 - coords.shape[1]))])
    return np.asarray(coords)


class _Residuals:
    """Range residuals of the measured edges plus hinge residuals of `hinge` pairs."""

    def __init__(self, p: Problem, hinge_a: np.ndarray, hinge_b: np.ndarray, weight: float) -> None:
        ei, ej, z = measured_edges(p)
        self.n = p.n_nodes
        self.i = np.concatenate([ei, hinge_a])
        self.j = np.concatenate([ej, hinge_b])
        self.m_edges = ei.size
        self.z = z
        self.radius_m = p.radius_m
        self.weight = weight
        m = self.i.size
        rows = np.repeat(np.arange(m), 4)
        cols = np.column_stack([2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1]).ravel()
        self._rows, self._cols = rows, cols
        self.dense = self.n <= DENSE_MAX_NODES

    def _geometry(self, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = flat.reshape(-1, 2)
        diff = x[self.j] - x[self.i]
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        return diff, dist

    def fun(self, flat: np.ndarray) -> np.ndarray:
        _, dist = self._geometry(flat)
        k = self.m_edges
        return np.concatenate(
            [dist[:k] - self.z, self.weight * np.maximum(self.radius_m - dist[k:], 0.0)]
        )

    def jac(self, flat: np.ndarray) -> np.ndarray | sp.csr_matrix:
        diff, dist = self._geometry(flat)
        u = diff / np.maximum(dist, _EPS)[:, None]
        k = self.m_edges
        scale = np.ones(dist.size)
        scale[k:] = np.where(dist[k:] < self.radius_m, -self.weight, 0.0)
        u = u * scale[:, None]
        vals = np.column_stack([-u[:, 0], -u[:, 1], u[:, 0], u[:, 1]]).ravel()
        mat = sp.csr_matrix((vals, (self._rows, self._cols)), shape=(dist.size, 2 * self.n))
        return mat.toarray() if self.dense else mat


def cost(p: Problem, x_m: np.ndarray, weight: float = HINGE_WEIGHT) -> float:
    """Half the sum of squared range residuals plus hinge residuals over ALL non-neighbours."""
    a, b = non_neighbour_pairs(p)
    r = _Residuals(p, a, b, weight).fun(np.asarray(x_m, dtype=float).ravel())
    return 0.5 * float(r @ r)


def _active_hinges(
    x_m: np.ndarray, a: np.ndarray, b: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    d = np.linalg.norm(x_m[b] - x_m[a], axis=1)
    close = d < radius_m
    return a[close], b[close]


def _lm_round(
    p: Problem, x_m: np.ndarray, a: np.ndarray, b: np.ndarray, max_nfev: int
) -> np.ndarray:
    ha, hb = _active_hinges(x_m, a, b, p.radius_m)
    res = _Residuals(p, ha, hb, HINGE_WEIGHT)
    n_res = res.i.size
    if n_res == 0:
        return x_m
    method = "lm" if res.dense and n_res >= 2 * p.n_nodes else "trf"
    kw: dict[str, object] = {"tr_solver": "exact"} if method == "trf" and res.dense else {}
    if method == "trf" and not res.dense:
        kw = {"tr_solver": "lsmr"}
    out = least_squares(
        res.fun,
        x_m.ravel(),
        jac=res.jac,
        method=method,
        max_nfev=max(int(max_nfev), 1),
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        **kw,
    )
    return np.asarray(out.x, dtype=float).reshape(-1, 2)


def check_start(p: Problem, x0_m: np.ndarray) -> np.ndarray:
    """x0_m as a float (n, 2) array; a wrong shape is a ConfigError."""
    x0 = np.asarray(x0_m, dtype=float)
    if x0.shape != (p.n_nodes, 2):
        raise ConfigError(f"start estimate must be ({p.n_nodes}, 2), got {x0.shape}")
    return x0


def start_point(p: Problem, x0_m: np.ndarray) -> np.ndarray:
    """(n, 2): the MDS-MAP estimate aligned to x0_m, or x0_m itself if it costs less."""
    x0 = check_start(p, x0_m)
    if not np.isfinite(x0).all():
        return mds_map(p)
    mds = align_rigid(x0, mds_map(p))
    return x0.copy() if cost(p, x0) <= cost(p, mds) else mds


def solve(
    p: Problem, x0_m: np.ndarray, cfg: SolverConfig, iterations: int | None = None
) -> SolveResult:
    """MDS-MAP (or the warm start) refined by LM with hinges. x0_m: (n, 2).

    iterations: the LM evaluation budget of this call (one active-set round); None runs up
    to MAX_ROUNDS rounds of at most cfg.iterations evaluations each. The result reports the
    budget (like the iterative methods), not the evaluations LM used.
    """
    x = start_point(p, x0_m)
    budget = cfg.iterations if iterations is None else iterations
    if p.n_nodes < 2 or not (~p.gated).any():
        return SolveResult(x, budget, residual_rms(x, p))
    a, b = non_neighbour_pairs(p)
    if iterations is not None:
        x = _lm_round(p, x, a, b, iterations) if iterations > 0 else x
    else:
        prev: tuple[np.ndarray, np.ndarray] | None = None
        for _ in range(MAX_ROUNDS):
            active = _active_hinges(x, a, b, p.radius_m)
            if prev is not None and np.array_equal(
                active[0] * p.n_nodes + active[1], prev[0] * p.n_nodes + prev[1]
            ):
                break
            prev = active
            x = _lm_round(p, x, a, b, max(cfg.iterations, 1))
    if not np.isfinite(x).all():
        raise DivergenceError("central LM left the finite range (degenerate ranges?)")
    return SolveResult(x, budget, residual_rms(x, p))
