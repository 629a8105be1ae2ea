"""Range error models: what a measured range adds to the true distance.

- `gaussian`: z = d + N(0, sigma^2), today's model (the paper's).
- `uwb`: two-way-ranging UWB (DWM1000-class) as published against motion-capture truth at
  1-9 m: a near-Gaussian core, a positive NLOS tail that is likelier at short range, rare
  gross outliers, a bias that persists per link, and dropouts. Its parameters (`UwbParams`)
  were fitted (300,000 draws, distances uniform in 1-9 m) to the published figures:

  | figure                       | published | this model |
  |------------------------------|-----------|------------|
  | median                       | +0.01 m   | +0.013 m   |
  | robust sigma (1.4826 MAD)    | 0.15 m    | 0.145 m    |
  | standard deviation           | 0.24 m    | 0.242 m    |
  | p95 / p99                    | +0.39 / +0.73 m | +0.39 / +0.74 m |
  | beyond 0.3 m / beyond 1 m    | 8% / 0.5% | 7.8% / 0.48% |
  | beyond 0.3 m, d < 2 m / > 6 m| 20% / ~1% | 19.9% / 1.0% |

  (tests/dcl_gcs/test_error_models.py holds the model to these figures.)
- `empirical`: a user's own calibration pairs (true_m, err_m), resampled by distance: a
  range draws an error from the calibration pairs of its distance bin.

Every model returns errors for a batch of true distances from a caller's generator, NaN for
a dropped range. No I/O here: the CLI reads an empirical CSV and passes the arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from dcl_gcs.errors import ConfigError


class ErrorModel(Protocol):
    """Draws range errors. true_m: (m,) true distances; returns (m,) errors (NaN: dropped)."""

    @property
    def name(self) -> str: ...

    @property
    def reported_std_m(self) -> float: ...

    def draw(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


@dataclass(frozen=True)
class Gaussian:
    """z = d + N(0, std_m^2)."""

    std_m: float = 0.0
    name: str = "gaussian"

    @property
    def reported_std_m(self) -> float:
        return self.std_m

    def draw(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return rng.normal(0.0, 1.0, size=np.shape(true_m)) * self.std_m


@dataclass(frozen=True)
class UwbParams:
    """The `uwb` model's parameters (fitted to the figures in the module docstring).

    Core: mean core_mean_m, std sqrt(bias_std_m^2 + jitter_std_m^2) = 0.126 m, of which
    bias_std_m persists per link and jitter_std_m is fresh per report.
    NLOS: a link is non-line-of-sight with probability nlos_near up to nlos_near_m, falling
    log-linearly to nlos_far from nlos_far_m on; its excess is lognormal (median
    nlos_median_m, log-sigma nlos_log_sigma) and persists with the link.
    Gross: with probability gross_p a report is off by U[gross_lo_m, gross_hi_m] (multipath).
    Dropout: a report is lost with probability dropout_p (`report_noise`, for a stream of
    reports). A link the engine holds keeps its latest report, so a one-shot draw (`draw`,
    what `simulate` measures) loses a link only with probability link_loss_p: a pair within
    R that is never measured breaks the unit-disk assumption the hinges and S1 gates rest
    on, so it is 0 by default and a knob for testing that.
    """

    core_mean_m: float = -0.0088
    bias_std_m: float = 0.10
    jitter_std_m: float = 0.0762
    nlos_near: float = 0.3715
    nlos_far: float = 0.0004
    nlos_near_m: float = 3.39
    nlos_far_m: float = 6.32
    nlos_median_m: float = 0.3066
    nlos_log_sigma: float = 0.5217
    gross_p: float = 0.0028
    gross_lo_m: float = 1.5
    gross_hi_m: float = 4.0
    dropout_p: float = 0.02
    link_loss_p: float = 0.0

    def nlos_probability(self, true_m: np.ndarray) -> np.ndarray:
        """(m,) probability that a link of true length true_m (m,) is NLOS."""
        span = max(self.nlos_far_m - self.nlos_near_m, 1e-9)
        t = np.clip((np.asarray(true_m, dtype=float) - self.nlos_near_m) / span, 0.0, 1.0)
        return np.exp(math.log(self.nlos_near) * (1.0 - t) + math.log(self.nlos_far) * t)


@dataclass(frozen=True)
class Uwb:
    """Heavy-tailed, positively biased, range-dependent UWB errors (see `UwbParams`)."""

    params: UwbParams = field(default_factory=UwbParams)
    name: str = "uwb"
    reported_std_m: float = 0.15  # what a UWB driver reports: the robust sigma

    def link_bias(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(m,) the persistent part of each link's error: core bias plus NLOS excess."""
        q = self.params
        d = np.asarray(true_m, dtype=float)
        core = q.core_mean_m + q.bias_std_m * rng.standard_normal(d.shape)
        nlos = rng.uniform(size=d.shape) < q.nlos_probability(d)
        excess = q.nlos_median_m * np.exp(q.nlos_log_sigma * rng.standard_normal(d.shape))
        return core + np.where(nlos, excess, 0.0)

    def report_noise(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(m,) the fresh part of one report's error (jitter, gross outlier; NaN: dropped)."""
        q = self.params
        shape = np.shape(true_m)
        jitter = q.jitter_std_m * rng.standard_normal(shape)
        gross = rng.uniform(size=shape) < q.gross_p
        jump = rng.uniform(q.gross_lo_m, q.gross_hi_m, size=shape)
        dropped = rng.uniform(size=shape) < q.dropout_p
        return np.where(dropped, np.nan, jitter + np.where(gross, jump, 0.0))

    def draw(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(m,) the report the engine holds per link: persistent bias plus fresh noise
        (NaN: a link lost for good, probability link_loss_p)."""
        e = self.link_bias(true_m, rng) + np.nan_to_num(self.report_noise(true_m, rng), nan=0.0)
        lost = rng.uniform(size=np.shape(true_m)) < self.params.link_loss_p
        return np.where(lost, np.nan, e)


@dataclass(frozen=True, eq=False)
class Empirical:
    """Resample a user's calibration errors by distance.

    true_m, err_m: (k,) calibration pairs. They are sorted by distance and cut into bins of
    at least min_per_bin pairs (at most max_bins); a range draws uniformly from its bin.
    """

    true_m: np.ndarray
    err_m: np.ndarray
    min_per_bin: int = 50
    max_bins: int = 20
    name: str = "empirical"
    _edges: np.ndarray = field(init=False, repr=False)
    _sorted_err: np.ndarray = field(init=False, repr=False)
    _starts: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.true_m, dtype=float).ravel()
        e = np.asarray(self.err_m, dtype=float).ravel()
        if t.size != e.size:
            raise ConfigError(f"calibration has {t.size} distances but {e.size} errors")
        if t.size < 10:
            raise ConfigError(f"calibration needs at least 10 pairs, got {t.size}")
        if not (np.isfinite(t).all() and np.isfinite(e).all()):
            raise ConfigError("calibration distances and errors must be finite")
        order = np.argsort(t, kind="stable")
        t, e = t[order], e[order]
        n_bins = int(max(1, min(self.max_bins, t.size // max(self.min_per_bin, 1))))
        starts = (np.arange(n_bins) * t.size) // n_bins
        # bin b holds sorted pairs starts[b]:starts[b+1]; edges are the midpoints between bins
        edges = 0.5 * (t[starts[1:] - 1] + t[starts[1:]])
        object.__setattr__(self, "_edges", edges)
        object.__setattr__(self, "_sorted_err", e)
        object.__setattr__(self, "_starts", np.append(starts, t.size))

    @property
    def reported_std_m(self) -> float:
        e = self._sorted_err
        return float(1.4826 * np.median(np.abs(e - np.median(e))))

    def draw(self, true_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        d = np.asarray(true_m, dtype=float)
        b = np.searchsorted(self._edges, d.ravel())
        lo, hi = self._starts[b], self._starts[b + 1]
        pick = lo + np.floor(rng.uniform(size=b.size) * (hi - lo)).astype(np.int64)
        return self._sorted_err[np.minimum(pick, hi - 1)].reshape(d.shape)


MODEL_NAMES = ("gaussian", "uwb", "empirical:FILE.csv")


def make_error_model(
    name: str, std_m: float = 0.0, calibration: tuple[np.ndarray, np.ndarray] | None = None
) -> ErrorModel:
    """A model by name: gaussian (std_m), uwb, or empirical (calibration = (true_m, err_m))."""
    if name == "gaussian":
        return Gaussian(std_m)
    if name == "uwb":
        return Uwb()
    if name == "empirical":
        if calibration is None:
            raise ConfigError("the empirical error model needs calibration data (true_m, err_m)")
        return Empirical(*calibration)
    raise ConfigError(f"unknown error model {name!r}; choose from {', '.join(MODEL_NAMES)}")


def error_statistics(err_m: np.ndarray) -> dict[str, float]:
    """The published figures of an error sample (m,): median, robust sigma, std, p95, p99,
    and the fractions beyond 0.3 m and 1 m (NaN, dropped, ignored)."""
    e = np.asarray(err_m, dtype=float)
    e = e[np.isfinite(e)]
    med = float(np.median(e))
    return {
        "median_m": med,
        "robust_sigma_m": float(1.4826 * np.median(np.abs(e - med))),
        "std_m": float(np.std(e)),
        "p95_m": float(np.quantile(e, 0.95)),
        "p99_m": float(np.quantile(e, 0.99)),
        "beyond_0_3": float(np.mean(e > 0.3)),
        "beyond_1": float(np.mean(e > 1.0)),
    }
