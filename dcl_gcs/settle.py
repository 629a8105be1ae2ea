"""When a warm start is kept, and which start a solve begins from (central and dcl-mds).

A warm start is settled when the RMS range residual is at most SETTLED_RMS_FRACTION * R
and no non-neighbour pair sits closer than (1 - SETTLED_HINGE_FRACTION) * R. A converged
estimate passes (its residual is the range noise); a random start (residual about R) and a
fold (non-neighbours on top of each other) fail. A settled start is kept as it is, so a
converged estimate keeps its frame tick after tick and no fresh start is computed at all;
otherwise the fresh start (MDS-MAP for `central`, DV-distance for `dcl-mds`) replaces the
warm one if it costs less. Both rules are functions of their inputs alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

SETTLED_RMS_FRACTION = 0.25  # a warm start with range RMS residual <= 0.25 R ...
SETTLED_HINGE_FRACTION = 0.5  # ... and no non-neighbour closer than R / 2 is kept


def is_settled(
    x_m: np.ndarray,
    range_i: np.ndarray,
    range_j: np.ndarray,
    range_m: np.ndarray,
    hinge_a: np.ndarray,
    hinge_b: np.ndarray,
    radius_m: float,
) -> bool:
    """True if x_m (n, 2) is settled on the ranges (m,) given the non-neighbour pairs (h,)."""
    x = np.asarray(x_m, dtype=float)
    if not np.isfinite(x).all() or range_i.size == 0:
        return False
    d = np.sqrt(np.sum((x[range_j] - x[range_i]) ** 2, axis=1))
    rms = float(np.sqrt(np.sum((d - range_m) ** 2) / range_i.size))
    if rms > SETTLED_RMS_FRACTION * radius_m:
        return False
    if hinge_a.size == 0:
        return True
    dn = np.sqrt(np.sum((x[hinge_b] - x[hinge_a]) ** 2, axis=1))
    return bool(float(dn.min()) >= (1.0 - SETTLED_HINGE_FRACTION) * radius_m)


def choose_start(
    x0_m: np.ndarray,
    settled: Callable[[np.ndarray], bool],
    fresh: Callable[[], np.ndarray],
    cost: Callable[[np.ndarray], float],
    align: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """(n, 2): x0_m if it is settled; else the fresh start (aligned to x0_m by `align` when
    given), or x0_m itself if it costs no more. A non-finite x0_m gives the fresh start."""
    x0 = np.asarray(x0_m, dtype=float)
    if not np.isfinite(x0).all():
        return fresh()
    if settled(x0):
        return x0.copy()
    other = fresh()
    if align is not None:
        other = align(x0, other)
    return x0.copy() if cost(x0) <= cost(other) else other
