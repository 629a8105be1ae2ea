"""`central`: the centralized reference, what a user with every range on one computer runs.

1. MDS-MAP initialisation (Shang et al. 2003): all-pairs shortest-path distances over the
   measured graph (the UAV's long edges included: a path through the UAV is still an upper
   bound of the true distance), then classical MDS (double centring, the top two
   eigenvectors). Pairs in different components get twice the largest finite distance.
2. Levenberg-Marquardt on the residuals `|x_i - x_j| - z_ij` of every measured edge, plus
   hinge residuals `HINGE_WEIGHT * max(0, R - |x_i - x_k|)` on every pair that is NOT an
   edge: the unit-disk graph says such a pair is farther apart than R, and the hinge pushes
   apart the pairs estimated closer. The hinge set is an active set (pairs within R of each
   other at the current estimate), refreshed between LM rounds, so the Jacobian stays sparse.

Robust loss (`cfg.loss`, default soft-L1; `dcl_gcs.robust`): the range residuals are
reweighted by IRLS between LM rounds (the hinges are not); the final weights come back as
`SolveResult.edge_weight`. A solve run to convergence then tries the flips
`localizability.flip_candidates` proposes and keeps a cheaper minimum (`repair_folds`).

Warm start (the incremental engine): a warm start that is already settled
(`dcl_gcs.settle`: range residuals and hinge violations small against R) is kept as it is and MDS-MAP is not
computed at all; otherwise the MDS-MAP estimate is aligned (rigid Procrustes) to `x0_m` and
whichever of the two has the lower cost starts LM. So a converged estimate keeps its frame
tick after tick, a tick costs only the LM evaluations, and a random start is replaced by
MDS-MAP. `iterations` bounds the function evaluations of LM per call; None runs to
convergence (at most `cfg.iterations` evaluations per round, MAX_ROUNDS active-set rounds).

Large swarms (from LARGE_FROM robots; below it every bit is as before). The start is
`mds_start.large_start` (landmark MDS of the ground graph, scaled to the ranges, robots
outside its main component placed from the UAV's ranges); each LM step solves the normal equations by
fixed-pattern assembly and sparse LDL^T with the symbolic factorization kept
(`dcl_gcs.normal_equations`, qdldl) instead of a fresh SuperLU; LM stops once a few
evaluations gain next to nothing, at most LARGE_MAX_ROUNDS rounds run, a round gaining under
LARGE_ROUND_GAIN ends them, and a tick's rounds share its evaluation budget; a warm start
whose ranges fit is kept (no MDS-MAP). At 2,000 robots (the `simulate` case of issue 14)
this took the solve from 2,067 SuperLU factorizations to about 200 LDL^T ones, and the
aligned RMSE from 8.4 to 2.9 m (docs/BENCHMARKS.md).

Bit-for-bit determinism. Every reduction here runs in numpy's or scipy.sparse's own
single-threaded loops (fixed order) or in SuperLU on small supernodes: no multithreaded
dense BLAS/LAPACK call (OpenBLAS `dgemm`, `dpotrf`, `dsyevd` give different bits with 1 and
2 threads from about 130 unknowns up). Measured on this machine with OpenBLAS 0.3.31:
scipy's MINPACK LM gave estimates that differed from call to call (up to 0.4 m after the
gauge freedom amplified a 3e-13 step difference), and `np.linalg.eigh` of a 250 x 250 matrix
differed between OPENBLAS_NUM_THREADS=1 and 2. Hence our own LM (sparse normal equations,
SuperLU) and a subspace iteration for the top MDS eigenvectors (`top_eigenvectors`).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from scipy.sparse.csgraph import shortest_path

from dcl_gcs import normal_equations, settle
from dcl_gcs.errors import ConfigError, DivergenceError
from dcl_gcs.mds_start import adjacency, large_start, measured_edges, top_eigenvectors
from dcl_gcs.mds_start import landmark_mds as landmark_mds
from dcl_gcs.metrics import align_rigid
from dcl_gcs.robust import robust_sigma, weights
from dcl_gcs.solver import Problem, SolverConfig, SolveResult, residual_rms

log = logging.getLogger(__name__)

HINGE_WEIGHT = 1.0
MAX_ROUNDS = 6
LM_TOL = 1e-12  # relative cost change, relative step, gradient: LM stops below any
IRLS_ROUNDS = 8  # extra reweighting rounds of a robust solve run to convergence
IRLS_TOL = 1e-4  # ... until no edge weight changes by more than this
TICK_IRLS_ROUNDS = 3  # reweighting rounds per engine tick (each with the tick's LM budget)
SIGMA_FLOOR_FRACTION = 1e-6  # the robust sigma never goes below this fraction of R
REPAIR_MAX_NODES = 100  # fold repair after a full solve, up to this many robots
REPAIR_ROUNDS = 3
REPAIR_NFEV = 30  # LM evaluations refining each flip
REPAIR_MIN_GAIN = 1e-9  # relative cost a repair must gain
_EPS = 1e-12
LANDMARK_FROM = 1000  # robots from which MDS-MAP is landmark MDS (no n x n distances)
KD_TREE_FROM = 150  # robots from which the close non-neighbours come from a k-d tree
LARGE_FROM = 1000  # robots from which LM stops on a geometric step and gain tolerance
LARGE_STEP_FRACTION = 1e-4  # ... a step that moves no robot by more than this x R
LARGE_GAIN_TOL = 1e-7  # ... or gains less than this relative cost
LARGE_WINDOW = 6  # ... or the last this many evaluations together ...
LARGE_WINDOW_GAIN = 3e-4  # ... gained less than this relative cost
LARGE_ROUND_GAIN = 1e-2  # an active-set / IRLS round that gains less ends the solve
LARGE_MAX_ROUNDS = 6  # active-set / IRLS rounds of a large solve run to convergence


def non_neighbour_pairs(p: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) arrays, a < b, of every pair with no measured edge (the hinge candidates)."""
    n = p.n_nodes
    i, j, _ = measured_edges(p)
    a, b = np.triu_indices(n, k=1)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = ~np.isin(a * n + b, lo * n + hi)
    return a[keep].astype(np.int64), b[keep].astype(np.int64)


def _edge_keys(p: Problem) -> np.ndarray:
    """(m,) sorted keys lo * n + hi of the measured edges (lo < hi)."""
    i, j, _ = measured_edges(p)
    return np.sort(np.minimum(i, j) * p.n_nodes + np.maximum(i, j))


def close_non_neighbours(
    p: Problem, x_m: np.ndarray, within_m: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(a, b), a < b sorted, of the pairs with no measured edge whose estimates x_m (n, 2)
    are closer than within_m (default R): the only hinges that are not zero there. Found
    with a k-d tree, so no n x n structure is built; the same pairs `non_neighbour_pairs`
    filtered by distance gives (falls back to that on a non-finite x_m)."""
    from scipy.spatial import cKDTree

    r = p.radius_m if within_m is None else within_m
    x = np.asarray(x_m, dtype=float)
    if p.n_nodes <= KD_TREE_FROM or not np.isfinite(x).all():
        a, b = non_neighbour_pairs(p)
    else:
        pairs = cKDTree(x).query_pairs(r * (1.0 + 1e-9) + _EPS, output_type="ndarray")
        pairs = pairs.astype(np.int64)
        pairs.sort(axis=1)
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        a, b = pairs[order, 0], pairs[order, 1]
        keys = _edge_keys(p)
        at = np.minimum(np.searchsorted(keys, a * p.n_nodes + b), max(keys.size - 1, 0))
        keep = keys[at] != a * p.n_nodes + b if keys.size else np.ones(a.size, dtype=bool)
        a, b = a[keep], b[keep]
    d = np.sqrt(np.sum((x[b] - x[a]) ** 2, axis=1))
    close = d < r
    return a[close], b[close]


# -- MDS-MAP --------------------------------------------------------------------------------
def mds_map(p: Problem) -> np.ndarray:
    """(n, 2) MDS-MAP estimate: classical MDS of the shortest-path distances (from
    LANDMARK_FROM robots `large_start`)."""
    n = p.n_nodes
    if n == 0:
        return np.empty((0, 2))
    if n >= LANDMARK_FROM:
        return large_start(p)
    adj = adjacency(p)
    d = shortest_path(adj, method="D", directed=False)
    finite = np.isfinite(d)
    big = 2.0 * float(d[finite].max()) if finite.any() else 1.0
    d = np.where(finite, d, max(big, p.radius_m))  # as _finite, kept inline: same bits
    sq = d * d
    centred = sq - sq.mean(axis=0) - sq.mean(axis=1)[:, None] + sq.mean()
    vals, vecs = top_eigenvectors(-0.5 * centred, 2)
    coords = vecs * np.sqrt(np.maximum(vals, 0.0))
    if coords.shape[1] < 2:
        coords = np.hstack([coords, np.zeros((n, 2 - coords.shape[1]))])
    return np.asarray(coords)


# -- residuals and cost ---------------------------------------------------------------------
class _Residuals:
    """Range residuals of the measured edges plus hinge residuals of `hinge` pairs."""

    def __init__(
        self,
        p: Problem,
        hinge_a: np.ndarray,
        hinge_b: np.ndarray,
        weight: float,
        edge_weight: np.ndarray | None = None,
    ) -> None:
        ei, ej, z = measured_edges(p)
        self.sqrt_w = None if edge_weight is None else np.sqrt(edge_weight)
        self.n = p.n_nodes
        self.i = np.concatenate([ei, hinge_a]).astype(np.int64)
        self.j = np.concatenate([ej, hinge_b]).astype(np.int64)
        self.m_edges = ei.size
        self.z = z
        self.radius_m = p.radius_m
        self.weight = weight
        m = self.i.size
        self._cols = np.column_stack(
            [2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1]
        ).ravel()
        self._indptr = np.arange(0, 4 * m + 1, 4)

    def _geometry(self, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = flat.reshape(-1, 2)
        dx = x[self.j, 0] - x[self.i, 0]
        dy = x[self.j, 1] - x[self.i, 1]
        return dx, dy, np.sqrt(dx * dx + dy * dy)

    def fun(self, flat: np.ndarray) -> np.ndarray:
        _, _, dist = self._geometry(flat)
        k = self.m_edges
        ranges = dist[:k] - self.z
        if self.sqrt_w is not None:
            ranges = ranges * self.sqrt_w
        return np.concatenate([ranges, self.weight * np.maximum(self.radius_m - dist[k:], 0.0)])

    def units(self, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ux, uy), each (residuals,): every row of the Jacobian is [-ux, -uy, ux, uy] at
        the columns of its robots i and j; inactive hinges give zeros."""
        dx, dy, dist = self._geometry(flat)
        k = self.m_edges
        scale = 1.0 / np.maximum(dist, _EPS)
        scale[k:] *= np.where(dist[k:] < self.radius_m, -self.weight, 0.0)
        if self.sqrt_w is not None:
            scale[:k] *= self.sqrt_w
        return dx * scale, dy * scale

    def jac(self, flat: np.ndarray) -> sp.csr_matrix:
        """(residuals, 2n) sparse Jacobian; inactive hinges give zero rows."""
        ux, uy = self.units(flat)
        vals = np.column_stack([-ux, -uy, ux, uy]).ravel()
        return sp.csr_matrix((vals, self._cols, self._indptr), shape=(ux.size, 2 * self.n))


def _half_sq(r: np.ndarray) -> float:
    return 0.5 * float(np.sum(r * r))  # numpy's pairwise sum: fixed order, one thread


def cost(p: Problem, x_m: np.ndarray, weight: float = HINGE_WEIGHT) -> float:
    """Half the sum of squared range residuals plus hinge residuals over all non-neighbours
    (those farther apart than R add nothing, so only the close ones are built)."""
    a, b = close_non_neighbours(p, x_m)
    return _half_sq(_Residuals(p, a, b, weight).fun(np.asarray(x_m, dtype=float).ravel()))


def is_settled(p: Problem, x_m: np.ndarray) -> bool:
    """True if x_m (n, 2) needs no MDS-MAP restart (`dcl_gcs.settle`, over every
    non-neighbour pair). MDS-MAP alone, before LM, has a larger cost than a converged
    estimate in every measured cell (docs/METHODS.md)."""
    ei, ej, z = measured_edges(p)
    a, b = close_non_neighbours(p, x_m)  # a pair farther than R cannot unsettle it
    return settle.is_settled(x_m, ei, ej, z, a, b, p.radius_m)


def _ranges_settled(p: Problem, x_m: np.ndarray) -> bool:
    """The settled test of a large swarm: the range residuals alone (`dcl_gcs.settle`).

    A warm start whose ranges fit keeps its frame even with folds left (LM works on them
    from there): MDS-MAP and the two costs of `choose_start` took 0.9 s of each unsettled
    tick at 10,000 robots."""
    ei, ej, z = measured_edges(p)
    none = np.empty(0, dtype=np.int64)
    return settle.is_settled(x_m, ei, ej, z, none, none, p.radius_m)


def _active_hinges(
    x_m: np.ndarray, a: np.ndarray, b: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    d = np.sqrt(np.sum((x_m[b] - x_m[a]) ** 2, axis=1))
    close = d < radius_m
    return a[close], b[close]


# -- Levenberg-Marquardt ----------------------------------------------------------------------
def _damped_step(a: sp.csc_matrix, g: np.ndarray, damp: np.ndarray) -> np.ndarray | None:
    """Solve (a + diag(damp)) step = -g with SuperLU; None if the factorization fails."""
    m = (a + sp.diags(damp)).tocsc()
    try:
        lu = spl.splu(m, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0)
    except RuntimeError:
        return None
    step = lu.solve(-g)
    return step if np.isfinite(step).all() else None


class _SuperLuSystem:
    """The normal equations by scipy.sparse products and SuperLU (below LARGE_FROM robots:
    the bits every recording and golden figure was made with)."""

    def __init__(self, res: _Residuals) -> None:
        self.res = res
        self.a: sp.csc_matrix | None = None

    def linearize(self, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g, diag): the gradient J^T r (2n,) and the diagonal of J^T J (2n,) at x."""
        jac = self.res.jac(x)
        jt = jac.T.tocsr()
        g = jt @ r
        self.a = (jt @ jac).tocsc()
        return g, self.a.diagonal()

    def step(self, g: np.ndarray, damp: np.ndarray) -> np.ndarray | None:
        assert self.a is not None  # linearize comes first (internal invariant)
        return _damped_step(self.a, g, damp)

    def close(self) -> None:
        self.a = None


class _LdlSystem:
    """The normal equations by fixed-pattern assembly and LDL^T with the symbolic analysis
    kept (`dcl_gcs.normal_equations`), from LARGE_FROM robots."""

    def __init__(self, res: _Residuals) -> None:
        self.res = res
        self.normals = normal_equations.pair_normals(res.n, res.i, res.j)
        self.data = np.empty(0)

    def close(self) -> None:
        normal_equations.keep(self.normals)

    def linearize(self, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ux, uy = self.res.units(x)
        self.data, g = self.normals.assemble(ux, uy, r)
        return g, self.normals.diagonal(self.data)

    def step(self, g: np.ndarray, damp: np.ndarray) -> np.ndarray | None:
        return self.normals.solve(self.data, damp, -g)


def levenberg_marquardt(res: _Residuals, x_m: np.ndarray, max_nfev: int) -> np.ndarray:
    """(n, 2): `lm_run(res, x_m, max_nfev).x_m`."""
    return lm_run(res, x_m, max_nfev)[0]


def lm_run(res: _Residuals, x_m: np.ndarray, max_nfev: int) -> tuple[np.ndarray, int, float, float]:
    """(x (n, 2), evaluations used, cost at x_m, cost at x): Levenberg-Marquardt
    (Marquardt's diagonal scaling, Nielsen's damping update) from x_m on res, at most
    max_nfev residual evaluations; the rigid-motion null space is damped away.

    Below LARGE_FROM robots the normal equations go to SuperLU and LM stops on LM_TOL
    (the bits of every recording). From LARGE_FROM robots they go to a kept LDL^T
    (`_LdlSystem`), and LM also stops after a step that moved no coordinate by more than
    LARGE_STEP_FRACTION * R, gained less than LARGE_GAIN_TOL of the cost, or ended
    LARGE_WINDOW evaluations (rejected steps count) that together gained less than
    LARGE_WINDOW_GAIN of it: on a sparse
    swarm a few robots in a fold otherwise zigzag for hundreds of steps (measured at 2,000
    robots: 700 steps moving one robot about 1 cm each, 7 cm net, gaining 3e-3 of the cost).
    """
    x = np.asarray(x_m, dtype=float).ravel().copy()
    r = res.fun(x)
    f = _half_sq(r)
    f0 = f
    nfev = 1
    large = res.n >= LARGE_FROM
    gain_tol = LARGE_GAIN_TOL if large else LM_TOL
    step_tol = LARGE_STEP_FRACTION * res.radius_m if large else 0.0
    system: _SuperLuSystem | _LdlSystem = _LdlSystem(res) if large else _SuperLuSystem(res)
    history = [f]
    lam = 1e-3  # relative to the diagonal of J^T J (Marquardt)
    nu = 2.0

    def done() -> tuple[np.ndarray, int, float, float]:
        system.close()
        return x.reshape(-1, 2), nfev, f0, f

    while nfev < max_nfev and f > 0.0:
        g, diag = system.linearize(x, r)
        if float(np.max(np.abs(g))) <= LM_TOL:
            break
        dscale = np.maximum(diag, _EPS * (1.0 + float(diag.max())))
        accepted = False
        while nfev < max_nfev:
            step = system.step(g, lam * dscale)
            if step is None:
                lam *= nu
                nu *= 2.0
                if lam > 1e16:
                    return done()
                continue
            predicted = 0.5 * float(np.sum(step * (lam * dscale * step - g)))
            if predicted <= gain_tol * f:  # converged: only rounding left to gain
                return done()
            x_new = x + step
            r_new = res.fun(x_new)
            nfev += 1
            f_new = _half_sq(r_new)
            better = bool(np.isfinite(f_new) and f_new < f)
            history.append(f_new if better else f)  # per evaluation: rejected ones count
            stalled = (
                large
                and len(history) > LARGE_WINDOW
                and history[-1 - LARGE_WINDOW] - history[-1] <= LARGE_WINDOW_GAIN * history[-1]
            )
            if better:
                rho = (f - f_new) / predicted if predicted > 0 else 1.0
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                small_step = float(np.sqrt(np.sum(step * step))) <= LM_TOL * (
                    LM_TOL + float(np.sqrt(np.sum(x * x)))
                )
                small_gain = f - f_new <= gain_tol * f
                small_step = small_step or float(np.max(np.abs(step))) <= step_tol
                x, r, f = x_new, r_new, f_new
                accepted = True
                if small_step or small_gain or stalled:
                    return done()
                break
            if stalled:
                return done()
            lam *= nu
            nu *= 2.0
            if lam > 1e16:
                return done()
        if not accepted:
            break
    return done()


def edge_weights(p: Problem, x_m: np.ndarray, loss: str) -> np.ndarray | None:
    """(m_measured,) IRLS weights of the measured edges at x_m (n, 2); None for plain."""
    if loss == "plain":
        return None
    ei, ej, z = measured_edges(p)
    r = np.sqrt(np.sum((x_m[ej] - x_m[ei]) ** 2, axis=1)) - z
    return weights(r, loss, robust_sigma(r, SIGMA_FLOOR_FRACTION * p.radius_m))


def _lm_round(
    p: Problem,
    x_m: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray] | None,
    max_nfev: int,
    edge_weight: np.ndarray | None = None,
) -> np.ndarray:
    """pairs: the non-neighbour pairs (None: the hinges active at x_m by k-d tree)."""
    if pairs is None:
        hinges = close_non_neighbours(p, x_m)
    else:
        hinges = _active_hinges(x_m, pairs[0], pairs[1], p.radius_m)
    return _lm_on(p, x_m, hinges, max_nfev, edge_weight)[0]


def _lm_on(
    p: Problem,
    x_m: np.ndarray,
    hinges: tuple[np.ndarray, np.ndarray],
    max_nfev: int,
    edge_weight: np.ndarray | None,
) -> tuple[np.ndarray, int, float, float]:
    """`lm_run` with the range edges of p and the hinge pairs (a, b) active at x_m."""
    res = _Residuals(p, hinges[0], hinges[1], HINGE_WEIGHT, edge_weight)
    if res.i.size == 0:
        return x_m, 0, 0.0, 0.0
    return lm_run(res, x_m, max(int(max_nfev), 1))


def refine(
    p: Problem,
    x_m: np.ndarray,
    max_nfev: int,
    pairs: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(n, 2): one plain-loss LM round from x_m (n, 2) as it is (no start logic), with the
    hinges active there; pairs: the non-neighbour pairs if already computed."""
    return _lm_round(p, np.asarray(x_m, dtype=float), pairs, max_nfev)


# -- the solve --------------------------------------------------------------------------------
def check_start(p: Problem, x0_m: np.ndarray) -> np.ndarray:
    """x0_m as a float (n, 2) array; a wrong shape is a ConfigError."""
    x0 = np.asarray(x0_m, dtype=float)
    if x0.shape != (p.n_nodes, 2):
        raise ConfigError(f"start estimate must be ({p.n_nodes}, 2), got {x0.shape}")
    return x0


def start_point(p: Problem, x0_m: np.ndarray) -> np.ndarray:
    """(n, 2): x0_m if it is settled; else the MDS-MAP estimate aligned to x0_m, or x0_m
    itself if it costs less."""
    x0 = check_start(p, x0_m)
    settled = _ranges_settled if p.n_nodes >= LARGE_FROM else is_settled
    return settle.choose_start(
        x0,
        lambda x: settled(p, x),
        lambda: mds_map(p),
        lambda x: cost(p, x),
        align=align_rigid,
    )


def solve(
    p: Problem,
    x0_m: np.ndarray,
    cfg: SolverConfig,
    iterations: int | None = None,
    repair: bool = True,
) -> SolveResult:
    """MDS-MAP (or the warm start) refined by LM with hinges. x0_m: (n, 2).

    iterations: the LM evaluation budget of this call (one active-set round); None runs up
    to MAX_ROUNDS rounds of at most cfg.iterations evaluations each. The result reports the
    budget (like the iterative methods), not the evaluations LM used. repair: a solve run
    to convergence ends with `repair_folds`.
    """
    x = start_point(p, x0_m)
    budget = cfg.iterations if iterations is None else iterations
    if p.n_nodes < 2 or not (~p.gated).any():
        return SolveResult(x, budget, residual_rms(x, p))
    prev_w: np.ndarray | None = None
    large = p.n_nodes >= LARGE_FROM
    if iterations is not None:
        left = iterations
        for _ in range(TICK_IRLS_ROUNDS if cfg.loss != "plain" and iterations > 0 else 1):
            w = edge_weights(p, x, cfg.loss)
            if left <= 0 or _same(w, prev_w):
                break
            x, used, f0, f1 = _lm_on(p, x, close_non_neighbours(p, x), left, w)
            prev_w = w
            if large:  # one budget for the tick's rounds; a round that gains nothing ends them
                left -= used
                if f0 - f1 <= LARGE_ROUND_GAIN * f0:
                    break
    else:
        prev: tuple[np.ndarray, np.ndarray] | None = None
        rounds = MAX_ROUNDS + (IRLS_ROUNDS if cfg.loss != "plain" else 0)
        for _ in range(min(rounds, LARGE_MAX_ROUNDS) if large else rounds):
            active = close_non_neighbours(p, x)
            w = edge_weights(p, x, cfg.loss)
            if (
                prev is not None
                and (w is None or _same(w, prev_w))
                and np.array_equal(active[0] * p.n_nodes + active[1], prev[0] * p.n_nodes + prev[1])
            ):
                break
            prev, prev_w = active, w
            x, _, f0, f1 = _lm_on(p, x, active, max(cfg.iterations, 1), w)
            if large and f0 - f1 <= LARGE_ROUND_GAIN * f0:
                break
        x = repair_folds(p, x, cfg) if repair else x
    if not np.isfinite(x).all():
        raise DivergenceError("central LM left the finite range (degenerate ranges?)")
    return SolveResult(x, budget, residual_rms(x, p), _full_weights(p, x, cfg.loss))


def repair_folds(p: Problem, x_m: np.ndarray, cfg: SolverConfig) -> np.ndarray:
    """(n, 2): x_m, or a lower-cost minimum found by flipping one robot or one hanging
    group (`localizability.flip_candidates`), refining each flip by REPAIR_NFEV LM
    evaluations and solving again from the cheapest; up to REPAIR_ROUNDS times. Only in
    a solve run to convergence (trials, simulate; not a service tick) and up to
    REPAIR_MAX_NODES robots: about 0.5 s for 25 robots. Halved the p90 aligned RMSE on
    UWB ranges (docs/METHODS.md)."""
    if p.n_nodes > REPAIR_MAX_NODES or p.n_nodes < 4:
        return x_m
    from dcl_gcs.localizability import flip_candidates

    ei, ej, z = measured_edges(p)
    pairs = non_neighbour_pairs(p)
    uav = None
    if p.emitter_edge is not None and p.emitter_edge.any():
        ends = np.concatenate([p.edge_i[p.emitter_edge], p.edge_j[p.emitter_edge]])
        uav = int(np.argmax(np.bincount(ends, minlength=p.n_nodes)))
    x = x_m
    for _ in range(REPAIR_ROUNDS):
        r = np.sqrt(np.sum((x[ej] - x[ei]) ** 2, axis=1)) - z
        sigma = robust_sigma(r, 1e-3 * p.radius_m)
        base = cost(p, x)
        best, best_cost = None, base * (1.0 - REPAIR_MIN_GAIN)
        for y0 in flip_candidates(x, ei, ej, z, p.radius_m, sigma, uav):
            y = refine(p, y0, REPAIR_NFEV, pairs)
            c = cost(p, y) if np.isfinite(y).all() else np.inf
            if c < best_cost:
                best, best_cost = y, c
        if best is None:
            break
        x = solve(p, best, cfg, None, repair=False).estimate_m
    return x


def _same(w: np.ndarray | None, prev_w: np.ndarray | None) -> bool:
    """True if the IRLS weights w moved by at most IRLS_TOL from prev_w (both present)."""
    if w is None or prev_w is None:
        return False
    return float(np.max(np.abs(w - prev_w), initial=0.0)) <= IRLS_TOL


def _full_weights(p: Problem, x_m: np.ndarray, loss: str) -> np.ndarray | None:
    """(m,) final IRLS weight of every Problem edge (gated edges 1), None for plain."""
    w = edge_weights(p, x_m, loss)
    if w is None:
        return None
    out = np.ones(p.n_edges)
    out[~p.gated] = w
    return out
