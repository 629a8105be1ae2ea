"""Robust losses by iteratively reweighted least squares (IRLS): weights and the scale.

A robust loss rho(r / c) replaces r^2 / 2 on each range residual r. IRLS minimises it by
alternating a weighted least-squares solve with weights w(r) = rho'(u) / u, u = r / c:

| loss     | rho(u)               | w(u)              |
|----------|----------------------|-------------------|
| plain    | u^2 / 2              | 1                 |
| huber    | u^2/2, |u| - 1/2     | min(1, 1 / |u|)   |
| soft_l1  | sqrt(1 + u^2) - 1    | 1 / sqrt(1 + u^2) |
| cauchy   | log(1 + u^2) / 2     | 1 / (1 + u^2)     |

The scale c is TUNING[loss] times a robust sigma of the residuals (1.4826 times their
median absolute deviation), or of the reported range std where the caller has it. The
tuning keeps the loss nearly quadratic on Gaussian noise (it costs nothing there: see
docs/METHODS.md) while a range 1 m off on a 0.15 m-sigma link gets a fraction of the pull.
Far from the solution (a random start) every residual is large, the sigma is large, and
the fit is the plain least-squares one: the robust loss does not shrink the basin.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from dcl_gcs.errors import ConfigError

Loss = Literal["plain", "huber", "soft_l1", "cauchy"]
LOSSES: tuple[Loss, ...] = ("plain", "huber", "soft_l1", "cauchy")
DEFAULT_LOSS: Loss = "soft_l1"  # new configurations; a recording without the key is "plain"
TUNING = {"plain": 1.0, "huber": 1.5, "soft_l1": 3.0, "cauchy": 2.4}
MAD_TO_SIGMA = 1.4826
OUTLIER_WEIGHT = 0.5  # an edge weighted below this is an outlier (soft_l1: |r| > 3.5 sigma)


def check_loss(loss: str) -> Loss:
    if loss not in LOSSES:
        raise ConfigError(f"loss must be one of {', '.join(LOSSES)}, got {loss!r}")
    return loss


def robust_sigma(residual_m: np.ndarray, floor_m: float = 0.0) -> float:
    """1.4826 * the median absolute deviation of residual_m (m,) about its median."""
    r = np.asarray(residual_m, dtype=float)
    if r.size == 0:
        return floor_m
    med = float(np.median(r))
    return max(MAD_TO_SIGMA * float(np.median(np.abs(r - med))), floor_m)


def weights(residual_m: np.ndarray, loss: str, sigma_m: float) -> np.ndarray:
    """(m,) IRLS weights in (0, 1] of residuals (m,) for `loss` at noise scale sigma_m."""
    r = np.asarray(residual_m, dtype=float)
    if loss == "plain" or sigma_m <= 0:
        return np.ones(r.shape)
    u = r / (TUNING[loss] * sigma_m)
    if loss == "huber":
        return np.minimum(1.0, 1.0 / np.maximum(np.abs(u), 1e-300))
    if loss == "soft_l1":
        return 1.0 / np.sqrt(1.0 + u * u)
    if loss == "cauchy":
        return 1.0 / (1.0 + u * u)
    raise ConfigError(f"unknown loss {loss!r}")


def rho(residual_m: np.ndarray, loss: str, sigma_m: float) -> np.ndarray:
    """(m,) the loss of each residual, scaled so that it is r^2 / 2 for small r."""
    r = np.asarray(residual_m, dtype=float)
    if loss == "plain" or sigma_m <= 0:
        return 0.5 * r * r
    c = TUNING[loss] * sigma_m
    u = r / c
    if loss == "huber":
        a = np.abs(u)
        return c * c * np.where(a <= 1.0, 0.5 * u * u, a - 0.5)
    if loss == "soft_l1":
        return c * c * (np.sqrt(1.0 + u * u) - 1.0)
    return c * c * 0.5 * np.log1p(u * u)
