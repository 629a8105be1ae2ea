"""The gradient kernel shared by the paper's four methods.

Every method minimises the stress `f = 1/4 * sum_e g_e * (|x_i - x_j|^2 - z_e^2)^2` over a set
of edges; the paper's update `x_i += alpha * sum_j Lambda_ij (x_j - x_i)` is a gradient step on
it. A fixed `alpha` diverges from random starts: the step grows with the cube of the
distances, and the UAV's long edges dominate. We therefore scale each node's step by a bound
on its own curvature (a Jacobi/diagonal preconditioner):

    c_i = sum over i's active edges of (3 |x_i - x_j|^2 + z_e^2)
    x_i += (alpha * sum_direct Lambda (x_j - x_i) + beta * sum_S1 S Lambda (x_k - x_i)) / c_i

`3 d^2 + z^2` bounds the norm of the edge's Hessian block, so by Gershgorin the scaled
Hessian has eigenvalues in [0, 2] and any gain below 1 is locally stable; far from the
solution the step grows only linearly with distance. `alpha` and `beta` are therefore
dimensionless fractions of a safe step (defaults 0.5, the paper's beta). Runs that still
leave the finite range (gains above 1 can) are detected and reported, never returned.

Positions inside the kernel are (2, n) arrays ("xy layout": a row per coordinate), which
keeps the gathers contiguous; the public functions take and return (n, 2).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:  # scipy is imported where a Problem first needs a sparse matrix
    import scipy.sparse as sp

from dcl_gcs.errors import ConfigError, DivergenceError
from dcl_gcs.fused_step import fused_kernel
from dcl_gcs.robust import DEFAULT_LOSS, check_loss

Order = Literal["synchronous", "sequential"]
CHECK_EVERY = 100
_EPS = 1e-12


@dataclass(frozen=True)
class SolverConfig:
    """Gains and schedule. alpha: direct-edge gain; beta: S1-edge gain (both in (0, 2)).

    loss: the range loss of the methods beyond the paper (`central`, `dcl-mds`; see
    `dcl_gcs.robust`); the paper's four methods stay literal and ignore it. A new config
    is robust (DEFAULT_LOSS); `from_dict` of a recorded config without the key is "plain",
    what every recording made before the key existed ran.
    unit_invariant: the kernel's curvature floor scales with R^2 (see `Problem`); False is
    the legacy fixed floor, which recordings made before the key existed ran with.
    """

    alpha: float = 0.5
    beta: float = 0.5
    iterations: int = 2000
    order: Order = "synchronous"
    loss: str = DEFAULT_LOSS
    unit_invariant: bool = True

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> SolverConfig:
        """A config from its recorded dict (`dataclasses.asdict`); a key the recording
        predates takes the value it ran with: loss plain, unit_invariant False."""
        return cls(**{"loss": "plain", "unit_invariant": False, **d})  # type: ignore[arg-type]  # validated in __post_init__

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha < 2.0:
            raise ConfigError(
                f"alpha must be in (0, 2) (a fraction of a safe step), got {self.alpha}"
            )
        if not 0.0 <= self.beta < 2.0:
            raise ConfigError(
                f"beta must be in [0, 2) (a fraction of a safe step), got {self.beta}"
            )
        if self.iterations < 0:
            raise ConfigError(f"iterations must be >= 0, got {self.iterations}")
        if self.order not in ("synchronous", "sequential"):
            raise ConfigError(f"order must be synchronous or sequential, got {self.order!r}")
        check_loss(self.loss)


@dataclass(frozen=True)
class Problem:
    """The edges one solve works on.

    edge_i, edge_j: (m,) int64 endpoints; target_m: (m,) the range each edge pulls towards;
    gain: (m,) alpha or beta per edge; gated: (m,) True for S1 edges, which act only while
    the estimates put their ends closer than radius_m.
    emitter_edge: optional (m,) bool, True for the UAV's long (range-to-everyone) edges; set
    by `build_problem`, used by methods beyond the paper (None: unknown).
    curvature_floor_m2: added to each node's curvature bound so an isolated node divides by
    no zero; `curvature_floor` makes it scale with R^2 (unit-invariant), the legacy value is
    a fixed 1e-12 m^2 (which made s1 and dcl-sparse drift by up to 1.2% when every length
    was scaled by 8: a gate that flips at a different iteration).
    """

    n_nodes: int
    edge_i: np.ndarray
    edge_j: np.ndarray
    target_m: np.ndarray
    gain: np.ndarray
    gated: np.ndarray
    radius_m: float
    emitter_edge: np.ndarray | None = None
    curvature_floor_m2: float = _EPS

    @property
    def n_edges(self) -> int:
        return int(self.edge_i.shape[0])

    @cached_property
    def target_sq(self) -> np.ndarray:
        return self.target_m * self.target_m

    @cached_property
    def _structure(self) -> _Structure:
        return _structure_of(self.n_nodes, self.edge_i, self.edge_j)

    @property
    def incidence(self) -> sp.csr_matrix:
        """(n, m) sparse: +1 at (edge_i, e), -1 at (edge_j, e). Shared: never write to it."""
        return self._structure.incidence

    @property
    def gather(self) -> sp.csr_matrix:
        """(m, n) sparse: row e gives x[edge_j] - x[edge_i] (one pass instead of two takes)."""
        return self._structure.gather

    @property
    def incidence_abs(self) -> sp.csr_matrix:
        """(n, m) sparse: +1 at both ends of each edge."""
        return self._structure.incidence_abs

    @cached_property
    def any_gated(self) -> bool:
        return bool(self.gated.any())

    @cached_property
    def gated_from(self) -> int:
        """Index of the first gated edge if the gated edges are exactly a tail, else -1."""
        k = int(np.count_nonzero(~self.gated))
        if not self.any_gated or self.gated[:k].any():
            return -1
        return k

    @cached_property
    def simple(self) -> bool:
        """No edge joins a node to itself (what the compiled step needs)."""
        return not bool(np.any(self.edge_i == self.edge_j))

    @cached_property
    def node_workspace(self) -> np.ndarray:
        """(3, n) scratch of the compiled step: per node, the step's sums and curvature."""
        return np.empty((3, self.n_nodes))

    @cached_property
    def workspace(self) -> _Workspace:
        m = self.n_edges
        return _Workspace(*(np.empty(m) for _ in range(6)))


@dataclass(frozen=True)
class _Structure:
    """A graph's incidence matrices: they depend on its edges' endpoints only."""

    incidence: sp.csr_matrix
    gather: sp.csr_matrix
    incidence_abs: sp.csr_matrix


_STRUCTURES: dict[tuple[int, bytes, bytes], _Structure] = {}
_STRUCTURES_KEPT = 4  # a live engine's topology, and a few a sweep alternates between
_STRUCTURES_LOCK = threading.Lock()  # the engine thread and a Dask worker's threads share it


def _structure_of(n_nodes: int, edge_i: np.ndarray, edge_j: np.ndarray) -> _Structure:
    """The incidence matrices of these edges, built once while the topology stands: a live
    engine's tick would otherwise build the same three CSR matrices again (the endpoints are
    compared by value, so the matrices, and every result, are the same bits)."""
    ei, ej = np.ascontiguousarray(edge_i, np.int64), np.ascontiguousarray(edge_j, np.int64)
    key = (n_nodes, ei.tobytes(), ej.tobytes())
    with _STRUCTURES_LOCK:
        found = _STRUCTURES.get(key)
    if found is not None:
        return found
    import scipy.sparse as sp

    m = len(ei)
    cols = np.arange(m)
    data = np.concatenate([np.ones(m), -np.ones(m)])
    inc = sp.csr_matrix(
        (data, (np.concatenate([ei, ej]), np.concatenate([cols, cols]))),
        shape=(n_nodes, m),
    )
    inc_abs = inc.copy()
    inc_abs.data = np.abs(inc_abs.data)
    found = _Structure(inc, (-inc.T).tocsr(), inc_abs)
    with _STRUCTURES_LOCK:
        if len(_STRUCTURES) >= _STRUCTURES_KEPT:
            _STRUCTURES.pop(next(iter(_STRUCTURES)))  # the oldest
        _STRUCTURES[key] = found
    return found


def curvature_floor(cfg: SolverConfig, radius_m: float) -> float:
    """The kernel's curvature floor (m^2) for a config: 1e-12 R^2, or the legacy 1e-12."""
    return _EPS * radius_m * radius_m if cfg.unit_invariant else _EPS


@dataclass(frozen=True)
class SolveResult:
    """estimate_m: (n, 2); residual_m: RMS of |x_i - x_j| - z over the ungated edges;
    edge_weight: (m,) the robust loss's final weight of each edge of the Problem, in (0, 1]
    (1: trusted; gated edges 1), None for a plain-loss solve. weigh: where a solver left
    the weights to be computed when read (`weights`), as an engine's chunk does whose
    weights the next chunk replaces."""

    estimate_m: np.ndarray
    iterations: int
    residual_m: float
    edge_weight: np.ndarray | None = None
    weigh: Callable[[], np.ndarray | None] | None = field(default=None, repr=False, compare=False)

    def weights(self) -> np.ndarray | None:
        """`edge_weight`, or `weigh()` computed now where the solver deferred it."""
        return self.edge_weight if self.weigh is None else self.weigh()


def step_sync(xy: np.ndarray, p: Problem) -> np.ndarray:
    """One synchronous (Jacobi) iteration; the gains are in `p.gain`. xy: (2, n), in place.

    The compiled pass of `dcl_gcs.fused_step` when numba is there (the same bits), else
    `step_sync_numpy`."""
    fused = fused_kernel()
    if fused is None or not p.simple:
        return step_sync_numpy(xy, p)
    w = p.node_workspace
    fused(
        xy[0],
        xy[1],
        p.edge_i,
        p.edge_j,
        p.target_sq,
        p.gain,
        p.gated,
        p.gated_from,
        p.any_gated,
        p.radius_m * p.radius_m,
        p.curvature_floor_m2,
        w[0],
        w[1],
        w[2],
    )
    return xy


def step_sync_numpy(xy: np.ndarray, p: Problem) -> np.ndarray:
    """`step_sync` in numpy. xy: (2, n), in place.

    Written with preallocated buffers (`out=`): at batch sizes the kernel is bound by
    memory traffic, not arithmetic.
    """
    w = p.workspace
    dx, dy, sq, lam, curv, tmp = w.dx, w.dy, w.sq, w.lam, w.curv, w.tmp
    x, y = xy[0], xy[1]
    dx[:] = p.gather @ x
    dy[:] = p.gather @ y
    np.multiply(dx, dx, out=sq)
    sq += np.multiply(dy, dy, out=tmp)
    np.subtract(sq, p.target_sq, out=lam)
    np.multiply(sq, 3.0, out=curv)
    curv += p.target_sq
    if p.gated_from >= 0:  # S1 edges are a contiguous tail: gate only that slice
        off = sq[p.gated_from :] >= p.radius_m * p.radius_m
        np.multiply(lam[p.gated_from :], ~off, out=lam[p.gated_from :])
        np.multiply(curv[p.gated_from :], ~off, out=curv[p.gated_from :])
    elif p.any_gated:
        off = p.gated & (sq >= p.radius_m * p.radius_m)
        lam[off] = 0.0
        curv[off] = 0.0
    lam *= p.gain
    inv_c = 1.0 / (p.incidence_abs @ curv + p.curvature_floor_m2)
    dx *= lam
    dy *= lam
    x += (p.incidence @ dx) * inv_c
    y += (p.incidence @ dy) * inv_c
    return xy


@dataclass(frozen=True)
class _Workspace:
    """Scratch arrays of the kernel, (m,) each."""

    dx: np.ndarray
    dy: np.ndarray
    sq: np.ndarray
    lam: np.ndarray
    curv: np.ndarray
    tmp: np.ndarray


@dataclass(frozen=True)
class _NodeEdges:
    """For each node: its incident edge ids and, per edge, the other end."""

    starts: np.ndarray
    edge: np.ndarray
    other: np.ndarray


def _node_edges(p: Problem) -> _NodeEdges:
    own = np.concatenate([p.edge_i, p.edge_j])
    other = np.concatenate([p.edge_j, p.edge_i])
    edge = np.concatenate([np.arange(p.n_edges), np.arange(p.n_edges)])
    order = np.argsort(own, kind="stable")
    starts = np.searchsorted(own[order], np.arange(p.n_nodes + 1))
    return _NodeEdges(starts, edge[order], other[order])


def step_sequential(xy: np.ndarray, p: Problem, adj: _NodeEdges) -> np.ndarray:
    """One Gauss-Seidel sweep (Alg. 1's order): node by node, each using the newest estimates.

    Alg. 1 also updates x_i after every single neighbour; we update once per node with the
    same normalised step, which keeps the sweep stable for the same gains.
    """
    r2 = p.radius_m * p.radius_m
    for node in range(p.n_nodes):
        lo, hi = adj.starts[node], adj.starts[node + 1]
        if lo == hi:
            continue
        e, o = adj.edge[lo:hi], adj.other[lo:hi]
        dx = xy[0, o] - xy[0, node]
        dy = xy[1, o] - xy[1, node]
        sq = dx * dx + dy * dy
        zsq = p.target_sq[e]
        active = ~p.gated[e] | (sq < r2)
        lam = np.where(active, sq - zsq, 0.0)
        c = float(np.sum(np.where(active, 3.0 * sq + zsq, 0.0))) + p.curvature_floor_m2
        w = p.gain[e] * lam
        xy[0, node] += float(np.dot(w, dx)) / c
        xy[1, node] += float(np.dot(w, dy)) / c
    return xy


def divergence_limit(x0_m: np.ndarray, p: Problem) -> float:
    """Coordinates past this are divergence: 1e3 times the problem's own length scale."""
    scale = max(
        float(np.ptp(x0_m, axis=0).max()) if x0_m.size else 0.0,
        float(p.target_m.max()) if p.n_edges else 0.0,
        p.radius_m,
    )
    return 1e3 * scale


def residual_rms(estimate_m: np.ndarray, p: Problem) -> float:
    """RMS of |x_i - x_j| - z over the ungated (measured) edges; 0 when there are none."""
    keep = ~p.gated
    if not keep.any():
        return 0.0
    d = np.linalg.norm(estimate_m[p.edge_j[keep]] - estimate_m[p.edge_i[keep]], axis=1)
    return float(np.sqrt(np.mean((d - p.target_m[keep]) ** 2)))


def iterate(
    p: Problem, x0_m: np.ndarray, cfg: SolverConfig, iterations: int | None = None
) -> SolveResult:
    """Run the kernel from x0_m (n, 2) for `iterations` (default cfg.iterations).

    Raises DivergenceError if the estimates leave the finite range.
    """
    k = cfg.iterations if iterations is None else iterations
    xy = np.array(x0_m, dtype=float).T.copy()
    limit = divergence_limit(x0_m, p)
    adj = _node_edges(p) if cfg.order == "sequential" else None
    with np.errstate(over="ignore", invalid="ignore"):
        for it in range(k):
            if adj is None:
                step_sync(xy, p)
            else:
                step_sequential(xy, p, adj)
            if (it + 1) % CHECK_EVERY == 0 or it + 1 == k:
                _check(xy, limit, it + 1, cfg)
    est = xy.T.copy()
    return SolveResult(est, k, residual_rms(est, p))


def _check(xy: np.ndarray, limit: float, it: int, cfg: SolverConfig) -> None:
    peak = float(np.max(np.abs(xy))) if xy.size else 0.0
    if not np.isfinite(peak) or peak > limit:
        raise DivergenceError(
            f"estimates diverged by iteration {it} (alpha={cfg.alpha}, beta={cfg.beta}); "
            "lower the gains (below 1 is locally stable)"
        )
