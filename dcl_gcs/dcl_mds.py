"""`dcl-mds`: distributed stress majorization with the unit-disk hinge, a DV-distance start
and flip repair. Beyond the paper; reaches the centralized optimum where DCL-Sparse stalls.

What each robot i uses: its own ranges z_ij (ground neighbours and the UAV), messages from
its 1-hop neighbours, and the UAV (which ranges to, and so talks to, every robot).

1. Distributed start (DV-distance, Niculescu & Nath 2003, with the UAV as the first anchor).
   The UAV is the origin; every robot knows its range r_i to it. The UAV names landmark L1
   (the robot with the largest r_i, which the UAV measured itself). Bellman-Ford flooding
   over the ground graph gives every robot its path length to the UAV and to L1 (one float
   per source per round, until no value changes). Robots send their path length to the UAV;
   the UAV computes the detour factor c = sum r_i / sum path_i and names landmark L2 (the
   robot farthest from both), whose flood follows. Each robot then knows distances to three
   anchors at known frame positions (UAV (0, 0), L1 on the +x axis, L2 above it) and solves
   the 2x2 linear multilateration, then moves onto its exact UAV circle |x_i| = r_i.
   Without a UAV, robot 0 plays the origin and r_i is its path length too.
2. Which start: each robot tests itself (`unsettled`: the RMS residual of its ranges and
   its closest 2-hop non-neighbour, `dcl_gcs.settle`). With every robot settled the warm
   start x0 is kept with no flood at all, so a converged estimate keeps its frame tick
   after tick. With at most REGIONAL_FRACTION unsettled, only their regions (each
   unsettled robot and its ground neighbours, by connected component) may take the DV
   start, aligned to x0 on the settled robots: a region's robots sum their local costs
   under both and agree on one bit (`restart_regions`): a robot that joins a settled swarm,
   or a local fold, restarts alone. Otherwise (a cold start) every robot sends the UAV its
   local cost under x0 and under the DV start (distances only, so the frames need not
   agree); the UAV keeps the cheaper and broadcasts one bit.
3. Refinement, one synchronous iteration (all robots at once):
       x_i += alpha * sum_e w_e (1 - t_e / d_e) (x_j - x_i) / sum_e w_e
   over i's active terms: every measured range (t = z_ij, w = 1) and every hinge pair
   (t = R, w = HINGE_WEIGHT) of a 2-hop non-neighbour k estimated closer than R. With
   alpha = 1 this is the local Guttman transform of distributed weighted MDS (Costa, Patwari
   & Hero 2006); since the graph Laplacian is at most twice its diagonal, alpha = 1/2 (the
   default) minimises a true majorizer of the stress, so the range stress cannot increase,
   and a step never leaves the neighbours' hull by more than the longest range: it cannot
   blow up. The fixed point is the least-squares (Gaussian ML) estimate on the ranges, the
   objective `central` minimises; only the hinge differs (2-hop pairs here, all pairs there).
   Robust loss (`cfg.loss`, default soft-L1): the range weights w are reweighted by IRLS
   every REWEIGHT_EVERY iterations (`term_weights`), from a settled start or after half
   the budget. From MOMENTUM_MIN_NODES robots each robot adds MOMENTUM times its own last
   move while the new step goes the same way (heavy ball with a per-robot restart, no
   message): a Jacobi-like step needs iterations that grow with the square of the hop
   diameter, and at 10,000 robots 2,000 plain iterations left 1.5x the CRLB.
4. Flip repair, every FLIP_EVERY iterations: each robot tries two mirror images of itself
   (across the line UAV-centroid of its neighbours, which keeps its UAV range, and across
   its neighbours' principal axis, which keeps ranges to near-collinear neighbours) and
   moves to one if its local cost drops and its gain beats every neighbour's (so two
   adjacent robots never flip at once).
5. Restarts, in a full solve only (`iterations=None`, at least RESTART_MIN_ITERATIONS, from
   an unsettled start, up to RESTART_MAX_NODES robots). A fit with a range residual or a
   2-hop hinge beyond INCONSISTENT_SIGMAS robust sigmas is a fold. The robots then restart
   from RESTARTS circle starts: each takes its UAV-range circle at an angle of its own seeded
   draw, so no message is needed. Each restart runs a quarter of the budget; the UAV sums the
   fit costs and keeps the cheapest, finished, if it beats the first fit. A service tick
   (the engine passes its iterations) never restarts.

Communication per iteration, each robot (floats; d = its ground degree):

| method     | to its 1-hop neighbours           | with the UAV                     |
|------------|-----------------------------------|----------------------------------|
| dcl-sparse | 2 (position) + 2d (relayed, S1)   | sends 2, receives 2              |
| dcl-mds    | 2 (position) + 2d (relayed, hinge)| sends 2, receives 2              |
|            | + 1 flip gain every FLIP_EVERY    |                                  |

Per solve call (one service tick) dcl-mds adds 2 floats per robot to the UAV for the
swarm's settled flag (the per-robot test needs no message) and, only while some robot is
unsettled, its start: about 3 * h floats per robot over h Bellman-Ford rounds (h is at most
the hop diameter), 3 floats to the UAV (or 1 float within a region and 6 sums for the
alignment), 2 bits back.
Not batchable: the start picks landmarks per connected swarm, and the start choice is one
decision per swarm, so a disjoint union of trials would couple them.

Modules: `dcl_mds_topology` (the terms by role, the kept sparse structure, local costs),
`dcl_mds_dv` (the floods and the DV start), `dcl_mds_regions` (the start choice, the regional
restart and the memo an engine keeps between ticks); here the refinement, flip repair and
the full solve's restarts. An engine's tick passes a memo (`solve(..., memo)`): regions
refused while unchanged are not tested again, and a chunk's edge weights are computed only
when read (`SolveResult.weights`).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from dcl_gcs.dcl_mds_dv import uav_ranges
from dcl_gcs.dcl_mds_regions import RestartMemo, is_settled, start
from dcl_gcs.dcl_mds_topology import (
    Topology,
    lengths,
    local_costs,
    range_residuals,
    range_rms,
    residuals,
    topology,
)
from dcl_gcs.errors import DivergenceError
from dcl_gcs.robust import rho, robust_sigma, weights
from dcl_gcs.solver import CHECK_EVERY, Problem, SolverConfig, SolveResult

log = logging.getLogger(__name__)

FLIP_EVERY = 25
RMS_SCALE_FRACTION = 0.5
REWEIGHT_EVERY = 5  # iterations between robust-loss (IRLS) reweightings
SIGMA_FLOOR_FRACTION = 1e-6  # the robust sigma never goes below this fraction of R
_EPS = 1e-12
RESTARTS = 4  # circle starts tried after an inconsistent full solve
RESTART_SHORTEN = 4  # ... each run for a quarter of the budget; the cheapest, if cheaper
# than the first fit, gets the rest of the budget and is kept if still cheaper
RESTART_MIN_ITERATIONS = 500  # ... of at least this many iterations (not a service tick)
RESTART_MAX_NODES = 200  # ... of at most this many robots (folds are a sparse-swarm failure)
RESTART_SEED = 12  # the circle starts' generator seed (fixed: solves are reproducible)
FIT_LOSS = "plain"
INCONSISTENT_SIGMAS = 5.0  # a residual beyond this many robust sigmas marks a fold
HINGE_MARGIN_FRACTION = 0.5  # hinge pairs within (1 + this) R are tested every step
MOMENTUM = 0.8  # heavy-ball momentum of the refinement, for swarms of at least ...
MOMENTUM_MIN_NODES = 1000  # ... this many robots (long hop diameters converge slowly)


_last: tuple[Problem, Topology] | None = None  # the Problem a tick's chunks share


def _topology_of(p: Problem) -> Topology:
    """topology(p), kept for the next call with the same Problem object (a tick's chunks)."""
    global _last
    last = _last
    if last is not None and last[0] is p:
        return last[1]
    top = topology(p)
    _last = (p, top)
    return top


# -- 2./3. cost and the majorization step -------------------------------------------------


def term_weights(
    top: Topology, x: np.ndarray, loss: str, converged: bool = False
) -> np.ndarray | None:
    """(terms,) stress weights with the range terms reweighted by the robust loss at x
    (n, 2) (IRLS; hinge terms keep HINGE_WEIGHT); None for the plain loss. Distributed:
    each robot weighs its own ranges; the scale is one robust sigma the UAV gathers.
    converged: x is settled in the second half of a solve, so its residuals are noise and
    the scale is the robust sigma alone (as `central`'s), not floored by the RMS residual
    (heavy-tailed errors inflate the RMS and made the loss less robust than central's)."""
    if loss == "plain":
        return None
    *_, w, k = top.terms
    r = range_residuals(top, x)
    # a first-order method converges slowly: residuals not yet converged are not outliers,
    # so the scale is at least RMS_SCALE_FRACTION of the RMS residual
    rms = float(np.sqrt(np.mean(r * r))) if r.size and not converged else 0.0
    sigma = robust_sigma(r, max(SIGMA_FLOOR_FRACTION * top.radius_m, RMS_SCALE_FRACTION * rms))
    out = w.copy()
    out[:k] = weights(r, loss, sigma)
    return out


def step(
    top: Topology,
    xy: np.ndarray,
    alpha: float,
    term_weight: np.ndarray | None = None,
    near: np.ndarray | None = None,
    range_denom: np.ndarray | None = None,
) -> np.ndarray:
    """One synchronous majorization iteration. xy: (2, n), updated in place.
    term_weight: (terms,) IRLS weights in place of the plain ones (`term_weights`).
    near: (h',) ascending indices of the hinge pairs that may be closer than R (the others
    are known to be farther: `near_hinges`); None tests them all. range_denom: (n,)
    `range_denominator(top, term_weight)`, when the caller keeps it for these weights.

    The range terms go through their (n, k) incidence; of the hinge terms only the active
    ones (closer than R: few, once the estimate has spread) are gathered and summed."""
    *_, w, k = top.terms
    if term_weight is not None:
        w = term_weight
    n = top.n_nodes
    x, y = xy[0], xy[1]
    ri, rj = top.range_i, top.range_j
    dx = x[rj] - x[ri]
    dy = y[rj] - y[ri]
    d = np.sqrt(dx * dx + dy * dy)
    g = w[:k] * (1.0 - top.range_z / np.maximum(d, _EPS))
    g = np.where(d > _EPS, g, 0.0)
    inc = top.range_incidence
    ux = inc @ (g * dx)
    uy = inc @ (g * dy)
    denom = range_denom if range_denom is not None else range_denominator(top, term_weight)
    hi, hj, wh = top.hinge_i, top.hinge_j, w[k:]
    if near is not None:
        hi, hj, wh = hi[near], hj[near], wh[near]
    if hi.size:
        hx = x[hj] - x[hi]
        hy = y[hj] - y[hi]
        close = np.flatnonzero(hx * hx + hy * hy < top.radius_m * top.radius_m)
        if close.size:
            ai, aj, wa = hi[close], hj[close], wh[close]
            hx, hy = hx[close], hy[close]
            dh = np.sqrt(hx * hx + hy * hy)
            gh = wa * (1.0 - top.radius_m / np.maximum(dh, _EPS))
            gh = np.where(dh > _EPS, gh, 0.0)
            ux = ux + np.bincount(ai, gh * hx, n) - np.bincount(aj, gh * hx, n)
            uy = uy + np.bincount(ai, gh * hy, n) - np.bincount(aj, gh * hy, n)
            denom = denom + np.bincount(ai, wa, n) + np.bincount(aj, wa, n)
    denom = denom + _EPS
    x += alpha * ux / denom
    y += alpha * uy / denom
    return xy


def range_denominator(top: Topology, term_weight: np.ndarray | None) -> np.ndarray:
    """(n,) each robot's summed range-term weight: its range degree for the plain weights,
    else of term_weight (terms,)."""
    if term_weight is None:
        return top.range_degree
    return np.asarray(top.range_incidence_abs @ term_weight[: top.range_i.size])


def near_hinges(top: Topology, xy: np.ndarray, reach_m: float) -> np.ndarray:
    """(h',) ascending indices of the hinge pairs closer than reach_m at xy (2, n): while
    no robot has moved by half of reach_m - R in all, no other pair can be active."""
    x, y = xy[0], xy[1]
    hx = x[top.hinge_j] - x[top.hinge_i]
    hy = y[top.hinge_j] - y[top.hinge_i]
    return np.flatnonzero(hx * hx + hy * hy < reach_m * reach_m)


# -- 4. flip repair ------------------------------------------------------------------------
def _reflect(x: np.ndarray, base: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(n, 2) mirror images of x across the lines base + s * direction (all (n, 2))."""
    u = direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), _EPS)
    rel = x - base
    along = np.einsum("ij,ij->i", rel, u)[:, None] * u
    return base + 2.0 * along - rel


def flip_repair(top: Topology, x: np.ndarray) -> tuple[np.ndarray, int]:
    """Move robots to a mirror image that lowers their local cost; returns (x, flips)."""
    adj = top.ground_adj
    deg = np.asarray(adj.sum(axis=1)).ravel()
    has = deg > 0
    if not has.any():
        return x, 0
    safe = np.maximum(deg, 1.0)[:, None]
    centroid = (adj @ x) / safe
    cov_xx = (adj @ (x[:, 0] ** 2)) / safe[:, 0] - centroid[:, 0] ** 2
    cov_yy = (adj @ (x[:, 1] ** 2)) / safe[:, 0] - centroid[:, 1] ** 2
    cov_xy = (adj @ (x[:, 0] * x[:, 1])) / safe[:, 0] - centroid[:, 0] * centroid[:, 1]
    angle = 0.5 * np.arctan2(2.0 * cov_xy, cov_xx - cov_yy)
    axis = np.column_stack([np.cos(angle), np.sin(angle)])
    candidates = [_reflect(x, centroid, axis)]
    if top.uav is not None:
        candidates.append(_reflect(x, np.broadcast_to(x[top.uav], x.shape), centroid - x[top.uav]))
    now = local_costs(top, x)
    best_gain = np.zeros(top.n_nodes)
    best = x.copy()
    for cand in candidates:
        gain = np.empty(top.n_nodes)
        # each robot evaluates its own move with everyone else held still
        for_all = _moved_costs(top, x, cand)
        gain[:] = now - for_all
        better = has & (gain > best_gain + 1e-12 * (1.0 + now))
        if top.uav is not None:
            better[top.uav] = False
        best_gain = np.where(better, gain, best_gain)
        best[better] = cand[better]
    mover = best_gain > 0
    if not mover.any():
        return x, 0
    # a robot moves only if its gain beats every ground neighbour's (ties: lower index)
    rows = np.concatenate([top.ground_i, top.ground_j])
    cols = np.concatenate([top.ground_j, top.ground_i])
    beaten = (best_gain[cols] > best_gain[rows]) | (
        (best_gain[cols] == best_gain[rows]) & (cols < rows)
    )
    blocked = np.zeros(top.n_nodes, dtype=bool)
    blocked[rows[beaten]] = True
    go = mover & ~blocked
    out = x.copy()
    out[go] = best[go]
    return out, int(go.sum())


def _moved_costs(top: Topology, x: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(n,) robot i's local cost if i alone moved to cand[i]."""
    i, j, t, w, k = top.terms
    d_i = np.linalg.norm(x[j] - cand[i], axis=1)  # i moved, j still
    d_j = np.linalg.norm(cand[j] - x[i], axis=1)  # j moved, i still
    r_i, r_j = d_i - t, d_j - t
    r_i[k:] = np.minimum(r_i[k:], 0.0)
    r_j[k:] = np.minimum(r_j[k:], 0.0)
    out = np.zeros(top.n_nodes)
    np.add.at(out, i, w * r_i * r_i)
    np.add.at(out, j, w * r_j * r_j)
    return 0.5 * out


# -- the solve -----------------------------------------------------------------------------
def _sum(v: np.ndarray) -> float:
    return float(np.sum(v))  # numpy's pairwise sum: fixed order, one thread


def solve(
    p: Problem,
    x0_m: np.ndarray,
    cfg: SolverConfig,
    iterations: int | None = None,
    memo: dict[str, Any] | None = None,
) -> SolveResult:
    """Start (warm or DV), then `iterations` (default cfg.iterations) majorization
    iterations with flip repair every FLIP_EVERY. x0_m: (n, 2). alpha is the relaxation
    (1/2: a true majorizer; up to 1: the plain local Guttman transform); beta is unused.

    A full solve (iterations None, at least RESTART_MIN_ITERATIONS) from an unsettled
    start, of at most RESTART_MAX_NODES robots, whose fit is inconsistent (`inconsistent`)
    is run again from RESTARTS circle starts (`circle_start`, a quarter of the budget
    each); the cheapest (`fit_cost`), finished, replaces it if it costs less.

    memo: what the caller's earlier solves remember (an engine's ticks: the regions whose
    restart was refused while unchanged are not tested again, `dcl_gcs.dcl_mds_regions`)."""
    k = cfg.iterations if iterations is None else iterations
    top = _topology_of(p)
    kept = None if memo is None else memo.setdefault("restart", RestartMemo())
    x, settled = start(top, x0_m, kept)
    est = _refine(top, p, x, k, cfg, settled)
    # a full solve only (the engine's ticks pass their iterations and never restart)
    full = iterations is None and k >= RESTART_MIN_ITERATIONS
    small = full and 0 < p.n_nodes <= RESTART_MAX_NODES
    if not settled and small and inconsistent(top, est):
        short = max(k // RESTART_SHORTEN, 1)
        fits = [
            _refine(top, p, circle_start(top, seed), short, cfg, False) for seed in range(RESTARTS)
        ]
        sigma = min(_fit_sigma(top, f) for f in [est, *fits])
        costs = [fit_cost(top, f, FIT_LOSS, sigma) for f in fits]
        best = int(np.argmin(costs))
        if costs[best] < fit_cost(top, est, FIT_LOSS, sigma):
            other = _refine(top, p, fits[best], k - short, cfg, False)
            if fit_cost(top, other, FIT_LOSS, sigma) < fit_cost(top, est, FIT_LOSS, sigma):
                est = other
    rms = range_rms(top, est)
    if memo is not None:  # an engine's chunk: its weights are computed only if read
        return SolveResult(est, k, rms, None, lambda: _edge_weights(p, top, est, cfg.loss))
    return SolveResult(est, k, rms, _edge_weights(p, top, est, cfg.loss))


def _refine(
    top: Topology, p: Problem, x: np.ndarray, k: int, cfg: SolverConfig, settled: bool
) -> np.ndarray:
    """(n, 2): k majorization iterations from x (n, 2), robust reweighting and flip repair."""
    xy = x.T.copy()
    scale = max(float(np.ptp(x, axis=0).max()) if x.size else 0.0, p.radius_m)
    if p.n_edges:
        scale = max(scale, float(p.target_m.max()))
    alpha = min(cfg.alpha, 1.0)
    # Until the estimate is settled its residuals are convergence error, not outliers: the
    # robust loss starts at a settled warm start, else after the first half of the budget.
    robust_from = 0 if cfg.loss != "plain" and settled else k // 2
    tw = term_weights(top, x, cfg.loss) if robust_from == 0 else None
    denom = range_denominator(top, tw)  # kept while tw stands
    margin = HINGE_MARGIN_FRACTION * p.radius_m
    near, moved = None, 0.0  # the hinge pairs that may be active; how far robots moved since
    vel: np.ndarray | None = None  # each robot's last move (momentum)
    momentum = MOMENTUM if top.n_nodes >= MOMENTUM_MIN_NODES else 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        for it in range(k):
            if near is None or moved >= 0.5 * margin:
                near, moved = near_hinges(top, xy, p.radius_m + margin), 0.0
            before = xy.copy()
            step(top, xy, alpha, tw, near, denom)
            if momentum > 0.0:
                if vel is not None:
                    ahead = np.sum((xy - before) * vel, axis=0) > 0.0
                    xy += momentum * vel * ahead
                vel = xy - before
            # each end of a pair moved at most this far: their distance changed by twice it
            moved += 2.0 * float(np.sqrt(np.max(np.sum((xy - before) ** 2, axis=0))))
            done = it + 1
            if done >= robust_from and done % REWEIGHT_EVERY == 0 and done < k:
                late = done >= k // 2 and cfg.loss != "plain" and is_settled(top, xy.T)
                tw = term_weights(top, xy.T, cfg.loss, late)
                denom = range_denominator(top, tw)
            if done % FLIP_EVERY == 0 and done < k:
                xy = flip_repair(top, xy.T)[0].T.copy()
                near, vel = None, None
            if done % CHECK_EVERY == 0 or done == k:
                peak = float(np.max(np.abs(xy))) if xy.size else 0.0
                if not np.isfinite(peak) or peak > 1e3 * scale + float(np.abs(x).max()):
                    raise DivergenceError(f"dcl-mds left the finite range by iteration {done}")
    return np.asarray(xy.T.copy())


# -- 5. restarts ---------------------------------------------------------------------------
def _fit_sigma(top: Topology, x: np.ndarray) -> float:
    return robust_sigma(range_residuals(top, x), SIGMA_FLOOR_FRACTION * top.radius_m)


def inconsistent(top: Topology, x_m: np.ndarray) -> bool:
    """True if the fit x_m (n, 2) has a range residual beyond INCONSISTENT_SIGMAS robust
    sigmas, or a 2-hop non-neighbour closer than R by as much: the mark of a fold, a local
    minimum the ranges disagree with (the UAV gathers one float per robot: its worst)."""
    sigma = _fit_sigma(top, x_m)
    worst = float(np.max(np.abs(range_residuals(top, x_m)), initial=0.0))
    if top.hinge_i.size:
        d = lengths(x_m, top.hinge_i, top.hinge_j)
        worst = max(worst, float(np.max(top.radius_m - d, initial=0.0)))
    return worst > INCONSISTENT_SIGMAS * sigma


def fit_cost(top: Topology, x_m: np.ndarray, loss: str, sigma_m: float) -> float:
    """The robust stress of a fit x_m (n, 2): the loss of its range residuals at scale
    sigma_m plus half the squared hinge residuals (what the restarts compare)."""
    r = residuals(top, x_m)
    k = top.range_i.size
    return _sum(rho(r[:k], loss, sigma_m)) + 0.5 * _sum(r[k:] * r[k:])


def circle_start(top: Topology, seed: int) -> np.ndarray:
    """(n, 2) a restart: each robot on its UAV-range circle (`_uav_ranges`) at an angle of
    its own, drawn from a generator seeded by (seed, robot id) (no messages at all)."""
    u = top.uav if top.uav is not None else 0
    r = uav_ranges(top, u) if top.n_nodes > 1 else np.zeros(top.n_nodes)
    angle = np.random.default_rng([RESTART_SEED, seed]).uniform(0.0, 2 * np.pi, top.n_nodes)
    x = r[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    x[u] = 0.0
    return np.asarray(x)


def _edge_weights(p: Problem, top: Topology, x: np.ndarray, loss: str) -> np.ndarray | None:
    """(m,) final IRLS weight of every Problem edge (gated edges 1), None for plain."""
    tw = term_weights(top, x, loss, is_settled(top, x))
    if tw is None:
        return None
    out = np.ones(p.n_edges)
    out[~p.gated] = tw[: top.range_i.size]
    return out
