"""Per-robot uncertainty: covariance from the gauge-fixed Fisher information at an estimate.

Range-only measurements fix a formation up to a rigid motion (3 gauge freedoms in the
plane). At an estimate x the information of the ranges is

    J = sum_e (w_e / sigma^2) a_e a_e^T,   a_e = u_ij at i, -u_ij at j  (2n,)

with w_e the robust loss's IRLS weights (1 for the plain loss). Its pseudo-inverse is the
covariance in the gauge that moves the formation least, which is the gauge of the errors
after a best rigid alignment (what `aligned_errors` measures); its 2 x 2 diagonal blocks are
each robot's covariance. sigma is the reported range std, else a robust sigma of the
residuals, corrected for the 2n - 3 degrees of freedom the fit absorbed; either is then
multiplied by the residuals' tail factor (`tail_factor`: a median 1.07 on fits of Gaussian
ranges, 1.14 on UWB ones, whose errors have heavier tails than their robust sigma says).

Only the rigid body of the main component gets a covariance; other robots get infinity
(their error is not bounded by the ranges). Dense: O(n^3), about 0.3 s at 500 robots.

`ELLIPSE_CHI2` makes the "2-sigma ellipse" hold 95.45% of a Gaussian error, as +-2 sigma does
in one dimension (chi-square with 2 degrees of freedom); `coverage` measures it.
"""

from __future__ import annotations

import math

import numpy as np

from dcl_gcs.reliability import datum_covariances, fit_datum, local_variance_factors, redundancy
from dcl_gcs.robust import robust_sigma
from dcl_gcs.solver import Problem

ELLIPSE_CHI2 = -2.0 * math.log(1.0 - 0.9545)  # 6.18: the 2D 95.45% ellipse
TAIL_CLIP_SIGMAS = 5.0  # residuals beyond this many robust sigmas are outliers, not tails


def tail_factor(residual_m: np.ndarray) -> float:
    """>= 1: the RMS of residuals (m,) within TAIL_CLIP_SIGMAS robust sigmas of their median,
    over their robust sigma. 1.0 on Gaussian noise (the clip trims 0.00006% of it); on the
    residuals of 50 fits (benchmarks/bench_robust.py) a median 1.07 on Gaussian ranges (a
    fit's residuals vary in spread from edge to edge) and 1.14 on UWB ones, whose per-link
    biases and NLOS excess make the errors heavier-tailed than the robust sigma alone says.
    Gross outliers, which the robust loss ignores, are left out."""
    r = np.asarray(residual_m, dtype=float)
    scale = robust_sigma(r)
    if r.size < 2 or scale <= 0:
        return 1.0
    med = float(np.median(r))
    core = r[np.abs(r - med) <= TAIL_CLIP_SIGMAS * scale] - med
    return max(float(np.sqrt(np.mean(core * core))) / scale, 1.0)


def range_sigma(
    x_m: np.ndarray, edge_i: np.ndarray, edge_j: np.ndarray, range_m: np.ndarray, n_free: int
) -> float:
    """A robust sigma of the range residuals at x_m (n, 2), inflated by sqrt(m / (m - n_free))
    for the degrees of freedom the fit absorbed (n_free = 2n - 3 of the rigid body) and by
    their `tail_factor`."""
    r = np.linalg.norm(x_m[edge_j] - x_m[edge_i], axis=1) - range_m
    m = r.size
    if m == 0:
        return 0.0
    dof = max(m - n_free, 1)
    return robust_sigma(r) * math.sqrt(m / dof) * tail_factor(r)


def _fisher(
    x: np.ndarray,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    sigma_m: float | np.ndarray,
    edge_weight: np.ndarray | None,
    members: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(fim (2k, 2k), idx (k,) the members' indices, keep (m,) the edges among them, their
    local ends ei, ej, unit vectors u (m_k, 2) and information info (m_k,) = w / sigma^2).
    k < 2 or no edge: an empty fim."""
    n = x.shape[0]
    inside = np.ones(n, dtype=bool) if members is None else np.asarray(members, dtype=bool)
    keep = inside[edge_i] & inside[edge_j]
    idx = np.flatnonzero(inside)
    if idx.size < 2 or not keep.any():
        e = np.zeros(0, dtype=np.int64)
        return np.zeros((0, 0)), idx, keep, e, e, np.zeros((0, 2)), np.zeros(0)
    local = np.full(n, -1, dtype=np.int64)
    local[idx] = np.arange(idx.size)
    ei, ej = local[edge_i[keep]], local[edge_j[keep]]
    sig = np.broadcast_to(np.asarray(sigma_m, dtype=float), edge_i.shape)[keep]
    w = np.ones(ei.size) if edge_weight is None else np.asarray(edge_weight, dtype=float)[keep]
    info = w / np.maximum(sig, 1e-12) ** 2
    d = x[idx][ei] - x[idx][ej]
    u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    k = idx.size
    fim = np.zeros((2 * k, 2 * k))
    blocks = info[:, None, None] * (u[:, :, None] * u[:, None, :])  # (m, 2, 2)
    for a, b, sign in ((ei, ei, 1.0), (ej, ej, 1.0), (ei, ej, -1.0), (ej, ei, -1.0)):
        for r in range(2):
            for c in range(2):
                np.add.at(fim, (2 * a + r, 2 * b + c), sign * blocks[:, r, c])
    return fim, idx, keep, ei, ej, u, info


def covariances(
    x_m: np.ndarray,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    sigma_m: float | np.ndarray,
    edge_weight: np.ndarray | None = None,
    members: np.ndarray | None = None,
) -> np.ndarray:
    """(n, 2, 2) covariance of each robot at estimate x_m (n, 2), in the gauge that moves the
    members least (the pseudo-inverse of the Fisher information).

    edge_*: (m,) measured edges; sigma_m: range std, scalar or (m,); edge_weight: (m,) IRLS
    weights or None; members: (n,) bool, the rigid body to fix the gauge on (default all).
    Robots outside `members` get an infinite covariance.
    """
    x = np.asarray(x_m, dtype=float)
    out = np.full((x.shape[0], 2, 2), np.inf)
    fim, idx, _, _, _, _, _ = _fisher(x, edge_i, edge_j, sigma_m, edge_weight, members)
    if fim.size == 0:
        return out
    cov = np.linalg.pinv(fim, hermitian=True)
    for t in range(idx.size):
        out[idx[t]] = cov[2 * t : 2 * t + 2, 2 * t : 2 * t + 2]
    return out


def trusted_covariances(
    x_m: np.ndarray,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    range_m: np.ndarray,
    sigma_m: float | np.ndarray,
    edge_weight: np.ndarray | None = None,
    members: np.ndarray | None = None,
    candidates: np.ndarray | None = None,
    tolerance_m: float | None = None,
    local_prior_dof: float | None = None,
) -> np.ndarray:
    """(n, 2, 2) `covariances` relative to the datum (`dcl_gcs.reliability`): the
    `candidates` (n,) bool (default: the members; e.g. the robots `localized`), less, with a
    tolerance_m, those whose 2-sigma radius exceeds it (`reliability.fit_datum`).

    local_prior_dof: if given, each robot's rows are first scaled by the square root of its
    local variance factor (from its own ranges' residuals, range_m (m,) the measured ranges,
    with this many prior degrees of freedom). Off by default: on the held-out seeds of
    benchmarks/bench_robust.py it added false alarms and no recall (docs/BENCHMARKS.md)."""
    x = np.asarray(x_m, dtype=float)
    out = np.full((x.shape[0], 2, 2), np.inf)
    fim, idx, keep, ei, ej, u, info = _fisher(x, edge_i, edge_j, sigma_m, edge_weight, members)
    if fim.size == 0:
        return out
    cov = np.linalg.pinv(fim, hermitian=True)
    if local_prior_dof is not None:
        r = np.linalg.norm(x[edge_j[keep]] - x[edge_i[keep]], axis=1) - np.asarray(range_m)[keep]
        red = redundancy(cov, ei, ej, u, info)
        f = local_variance_factors(idx.size, ei, ej, info * r * r, red, local_prior_dof)
        scale = np.repeat(np.sqrt(f), 2)
        cov = scale[:, None] * cov * scale[None, :]
    cand = np.ones(x.shape[0], dtype=bool) if candidates is None else np.asarray(candidates)
    datum = cand.astype(bool)[idx]
    if tolerance_m is not None and tolerance_m > 0:
        blocks, _ = fit_datum(cov, x[idx], datum, tolerance_m)
    else:
        blocks = datum_covariances(cov, x[idx], datum)
    out[idx] = blocks
    return out


def std_from_cov(cov: np.ndarray) -> np.ndarray:
    """(n,) a robot's position std: sqrt of the trace of its (2, 2) covariance (n, 2, 2)."""
    return np.sqrt(np.trace(cov, axis1=1, axis2=2))


def coverage(
    truth_m: np.ndarray,
    estimate_m: np.ndarray,
    cov: np.ndarray,
    chi2: float = ELLIPSE_CHI2,
    on: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) True where the robot's error, after the best rigid alignment of the estimate to
    the truth (fitted on the robots `on` (n,) bool, default all: the datum the covariances
    are relative to), lies inside its ellipse e^T C^-1 e <= chi2 (C rotated with the
    estimate). Robots with an infinite covariance count as inside."""
    t = np.asarray(truth_m, dtype=float)
    e = np.asarray(estimate_m, dtype=float)
    sel = np.ones(t.shape[0], dtype=bool) if on is None else np.asarray(on, dtype=bool)
    if sel.sum() < 3:
        sel = np.ones(t.shape[0], dtype=bool)
    mt, me = t[sel].mean(axis=0), e[sel].mean(axis=0)
    u, _, vt = np.linalg.svd((e[sel] - me).T @ (t[sel] - mt))
    rot = u @ vt  # row vectors: aligned = (e - me) @ rot + mt
    err = (e - me) @ rot + mt - t
    inside = np.ones(t.shape[0], dtype=bool)
    for k in range(t.shape[0]):
        if not np.isfinite(cov[k]).all():
            continue
        c = rot.T @ cov[k] @ rot
        try:
            m2 = float(err[k] @ np.linalg.solve(c, err[k]))
        except np.linalg.LinAlgError:
            continue
        inside[k] = m2 <= chi2
    return inside


def robot_std(
    problem: Problem,
    x_m: np.ndarray,
    members: np.ndarray,
    sigma_m: float | None = None,
    edge_weight: np.ndarray | None = None,
    candidates: np.ndarray | None = None,
    tolerance_m: float | None = None,
) -> np.ndarray:
    """(n,) position std of each robot on a Problem's measured edges at x_m (n, 2), from
    `trusted_covariances`.

    members: (n,) the rigid body (`Localizability.rigid`); sigma_m: the reported range std
    (times the residuals' `tail_factor`; None: `range_sigma`); edge_weight: (m_measured,)
    IRLS weights or None; candidates: (n,) bool, the robots the datum may hold (the
    `localized` ones; None: the members); tolerance_m: the 2-sigma radius beyond which a
    robot leaves the datum (`mark_uncertain`'s tolerance; None: no robot leaves).
    """
    keep = ~problem.gated
    ei, ej, z = problem.edge_i[keep], problem.edge_j[keep], problem.target_m[keep]
    if sigma_m is None:
        sigma_m = range_sigma(x_m, ei, ej, z, max(2 * int(np.sum(members)) - 3, 0))
    else:
        sigma_m = sigma_m * tail_factor(np.linalg.norm(x_m[ej] - x_m[ei], axis=1) - z)
    cov = trusted_covariances(
        x_m, ei, ej, z, sigma_m, edge_weight, members, candidates, tolerance_m
    )
    return std_from_cov(cov)
