"""Theorem 1's bounds on the S1 gain beta, computed for a scenario.

For an S1 edge (i, k) through j the paper defines the S1 noise
    eta_ik = 2 d_kj d_ij cos(theta) + eta_kj + eta_ij
             - 2 sqrt((d_kj^2 + eta_kj)(d_ij^2 + eta_ij)) cos(theta_hat)
and bounds  1 / max(eta_ik, eps) <= beta <= 1 / ((d_ij + d_jk)/2 + eta_ik).

The paper writes the angles as differences a_hkj - a_hij about a reference robot h; that
difference is the angle at j between the directions to k and to i, which is what we use
(theta from the truth, theta_hat from the law of cosines with every squared distance
inflated by its eta). The paper sets eta_kj = eta_ij = 0.05; that is our default.
The bounds are in the paper's own gain units; see docs for how they relate to ours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcl_gcs.graph import S1Edges


@dataclass(frozen=True)
class BetaBounds:
    """Per-S1-edge bounds, shape (s,), and their summaries."""

    lower: np.ndarray
    upper: np.ndarray

    @property
    def median_lower(self) -> float:
        return float(np.median(self.lower)) if self.lower.size else float("nan")

    @property
    def median_upper(self) -> float:
        return float(np.median(self.upper)) if self.upper.size else float("nan")

    @property
    def feasible(self) -> tuple[float, float]:
        """(max lower, min upper): the betas satisfying every edge (empty if lo > hi)."""
        if not self.lower.size:
            return (float("nan"), float("nan"))
        return (float(self.lower.max()), float(self.upper.min()))


def beta_bounds(
    truth_m: np.ndarray, s1: S1Edges, eta: float = 0.05, eps: float = 1e-3
) -> BetaBounds:
    """Theorem 1's bounds for every S1 edge of a scenario. truth_m: (n, 2)."""
    pi, pj, pk = truth_m[s1.edge_i], truth_m[s1.via], truth_m[s1.edge_k]
    d_ij = np.linalg.norm(pi - pj, axis=1)
    d_kj = np.linalg.norm(pk - pj, axis=1)
    d_ik = np.linalg.norm(pi - pk, axis=1)
    cos_t = np.clip(np.einsum("ij,ij->i", pi - pj, pk - pj) / (d_ij * d_kj), -1.0, 1.0)
    a2, b2, c2 = d_ij**2 + eta, d_kj**2 + eta, d_ik**2 + eta
    cos_hat = np.clip((a2 + b2 - c2) / (2.0 * np.sqrt(a2 * b2)), -1.0, 1.0)
    eta_ik = 2.0 * d_kj * d_ij * cos_t + 2.0 * eta - 2.0 * np.sqrt(a2 * b2) * cos_hat
    lower = 1.0 / np.maximum(eta_ik, eps)
    upper = 1.0 / ((d_ij + d_kj) / 2.0 + eta_ik)
    return BetaBounds(lower, upper)
