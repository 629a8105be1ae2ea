"""How far a robot's covariance can be trusted: local variance factors and the datum.

Two corrections to the Fisher covariance of a range-only fit (`uncertainty.covariances`),
both from geodetic network adjustment:

- **Local variance factor** (an option, off by default: on held-out seeds it added false
  alarms and no recall). The covariance scales one range sigma over the whole swarm. A
  robot whose own ranges fit worse than that (a biased or NLOS link among few) is more
  uncertain than the global sigma says. Each range's redundancy number r_e = 1 - h_e (h the
  diagonal of the weighted hat matrix, 0 < r_e < 1) says how much of its error shows in its
  residual; a robot's factor is the sum of its ranges' squared standardized residuals over
  the sum of their redundancies, shrunk towards 1 by LOCAL_PRIOR_DOF prior degrees of freedom
  (the posterior mean of a variance factor with a scaled inverse chi-square prior centred on
  the global sigma). Factors below 1 are kept at 1: few ranges cannot show a robot to be
  better than the swarm.
- **Datum (Baarda's S-transformation).** Range-only covariances are defined up to the 3 rigid
  motions; the pseudo-inverse puts them in the gauge that moves all robots least. One robot
  on a near-flex (two nearly collinear ranges) then has a huge variance, and the gauge spreads
  a share of it to every robot: all look uncertain, though aligned on the rest they are
  accurate. `datum_covariances` expresses the covariance relative to the best rigid fit on a
  chosen set of robots (the datum), and `fit_datum` drops from the datum, widest first,
  robots whose 2-sigma radius exceeds the tolerance, so that each robot's std is its error
  relative to the robots that are well determined.
"""

from __future__ import annotations

import numpy as np

LOCAL_PRIOR_DOF = 6.0  # prior degrees of freedom of the global sigma, when local factors are on
DATUM_DROP_FRACTION = 0.5  # a pass drops the wide datum robots at least this wide of the widest


def redundancy(
    cov: np.ndarray, edge_i: np.ndarray, edge_j: np.ndarray, unit: np.ndarray, info: np.ndarray
) -> np.ndarray:
    """(m,) redundancy numbers 1 - h_e in [0, 1] of ranges between local indices edge_i,
    edge_j (m,), unit vectors unit (m, 2) and information info (m,) (weight / sigma^2), given
    cov (2k, 2k), the pseudo-inverse of their Fisher information."""
    a, b = 2 * edge_i, 2 * edge_j
    blk = np.empty((edge_i.size, 2, 2))
    for r in range(2):
        for c in range(2):
            blk[:, r, c] = (
                cov[a + r, a + c] + cov[b + r, b + c] - cov[a + r, b + c] - cov[b + r, a + c]
            )
    h = info * np.einsum("mi,mij,mj->m", unit, blk, unit)
    return np.asarray(np.clip(1.0 - h, 0.0, 1.0))


def local_variance_factors(
    k: int,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    std_residual2: np.ndarray,
    redundancy_e: np.ndarray,
    prior_dof: float = LOCAL_PRIOR_DOF,
) -> np.ndarray:
    """(k,) each robot's variance factor, >= 1: (prior_dof + sum of its ranges' squared
    standardized residuals std_residual2 (m,)) / (prior_dof + sum of their redundancies
    redundancy_e (m,)); edge_i, edge_j (m,) local robot indices."""
    num = np.full(k, float(prior_dof))
    den = np.full(k, float(prior_dof))
    for end in (edge_i, edge_j):
        np.add.at(num, end, std_residual2)
        np.add.at(den, end, redundancy_e)
    return np.asarray(np.maximum(num / np.maximum(den, 1e-12), 1.0))


def _gauge_basis(x_m: np.ndarray) -> np.ndarray:
    """(2k, 3) the rigid motions of x_m (k, 2): x and y translation, rotation about the centroid."""
    k = x_m.shape[0]
    g = np.zeros((2 * k, 3))
    g[0::2, 0] = 1.0
    g[1::2, 1] = 1.0
    c = x_m - x_m.mean(axis=0)
    g[0::2, 2] = -c[:, 1]
    g[1::2, 2] = c[:, 0]
    return g


def datum_covariances(cov: np.ndarray, x_m: np.ndarray, datum: np.ndarray) -> np.ndarray:
    """(k, 2, 2) each robot's covariance block of cov (2k, 2k) (any gauge) at x_m (k, 2),
    relative to the best rigid fit on the robots `datum` (k,) bool: the diagonal blocks of
    S cov S^T, S = I - G (G_D^T G)^-1 G_D^T. Fewer than 3 datum robots: all of them."""
    k = x_m.shape[0]
    d = np.asarray(datum, dtype=bool)
    if d.sum() < 3:
        d = np.ones(k, dtype=bool)
    g = _gauge_basis(x_m)
    gd = g * np.repeat(d, 2)[:, None].astype(float)
    m = np.linalg.solve(gd.T @ g, gd.T)  # (3, 2k): the rigid motion fitted on the datum
    mc = m @ cov  # (3, 2k)
    mcm = mc @ m.T  # (3, 3)
    t = np.arange(k)
    diag = cov.reshape(k, 2, k, 2)[t, :, t, :]  # (k, 2, 2)
    gt = g.reshape(k, 2, 3)
    cross = gt @ mc.reshape(3, k, 2).transpose(1, 0, 2)  # (k, 2, 2)
    return np.asarray(diag - cross - cross.transpose(0, 2, 1) + gt @ mcm @ gt.transpose(0, 2, 1))


def fit_datum(
    cov: np.ndarray, x_m: np.ndarray, candidates: np.ndarray, tolerance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(blocks (k, 2, 2), datum (k,) bool): the covariance blocks relative to the datum, which
    starts at `candidates` (k,) bool and loses, a pass at a time, its robots whose 2-sigma
    radius (2 sqrt(trace)) exceeds tolerance_m, the widest first (those at least
    DATUM_DROP_FRACTION as wide as the widest), until none does or 3 are left."""
    datum = np.asarray(candidates, dtype=bool).copy()
    while True:
        blocks = datum_covariances(cov, x_m, datum)
        radius = 2.0 * np.sqrt(np.maximum(np.trace(blocks, axis1=1, axis2=2), 0.0))
        wide = datum & (radius > tolerance_m)
        if not wide.any() or datum.sum() <= 3:
            return blocks, datum
        drop = wide & (radius >= DATUM_DROP_FRACTION * radius[wide].max())
        if datum.sum() - drop.sum() < 3:
            return blocks, datum
        datum &= ~drop
