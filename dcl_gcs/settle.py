"""When a warm start is kept, and which start a solve begins from (central and dcl-mds).

A warm start is settled when the RMS range residual is at most SETTLED_RMS_FRACTION * R
and no non-neighbour pair sits closer than (1 - SETTLED_HINGE_FRACTION) * R. A converged
estimate passes (its residual is the range noise); a random start (residual about R) and a
fold (non-neighbours on top of each other) fail. A settled start is kept as it is, so a
converged estimate keeps its frame tick after tick and no fresh start is computed at all;
otherwise the fresh start (MDS-MAP for `central`, DV-distance for `dcl-mds`) replaces the
warm one if it costs less. Both rules are functions of their inputs alone.

The same test per robot (`unsettled_nodes`: its own ranges' RMS residual, its own closest
non-neighbour) lets a solver keep the settled part of a large swarm and restart only the
unsettled regions (`dcl_gcs.dcl_mds.start_point`): one bad robot among 10,000 no longer
unsettles all of them. A swarm whose every robot is settled is settled.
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
    return settle_state(x_m, range_i, range_j, range_m, hinge_a, hinge_b, radius_m)[1]


def unsettled_nodes(
    x_m: np.ndarray,
    range_i: np.ndarray,
    range_j: np.ndarray,
    range_m: np.ndarray,
    hinge_a: np.ndarray,
    hinge_b: np.ndarray,
    radius_m: float,
) -> np.ndarray:
    """(n,) True for each robot of x_m (n, 2) that fails the settled test on its own terms:
    the RMS residual of its ranges (m,) above SETTLED_RMS_FRACTION * R, or one of its
    non-neighbour pairs (h,) closer than (1 - SETTLED_HINGE_FRACTION) * R. A robot with no
    range is unsettled; a non-finite x_m unsettles every robot."""
    return settle_state(x_m, range_i, range_j, range_m, hinge_a, hinge_b, radius_m, True)[0]


def settle_state(
    x_m: np.ndarray,
    range_i: np.ndarray,
    range_j: np.ndarray,
    range_m: np.ndarray,
    hinge_a: np.ndarray,
    hinge_b: np.ndarray,
    radius_m: float,
    per_robot: bool = False,
) -> tuple[np.ndarray, bool]:
    """(unsettled robots (n,) as `unsettled_nodes`, or all False unless per_robot; the swarm
    settled as `is_settled`), from one pass over the ranges and pairs."""
    x = np.asarray(x_m, dtype=float)
    n = x.shape[0]
    if not np.isfinite(x).all():
        return np.ones(n, dtype=bool), False
    bad = np.zeros(n, dtype=bool)
    if range_i.size == 0:
        return ~bad if per_robot else bad, False
    dx = x[range_j, 0] - x[range_i, 0]
    dy = x[range_j, 1] - x[range_i, 1]
    sq = (np.sqrt(dx * dx + dy * dy) - range_m) ** 2
    rms = float(np.sqrt(np.sum(sq) / range_i.size))
    settled = rms <= SETTLED_RMS_FRACTION * radius_m
    if per_robot:
        ends = np.concatenate([range_i, range_j])
        count = np.bincount(ends, minlength=n)
        total = np.bincount(ends, np.concatenate([sq, sq]), minlength=n)
        limit = (SETTLED_RMS_FRACTION * radius_m) ** 2
        bad = (count == 0) | (total > limit * count)
    elif not settled:
        return bad, False
    if hinge_a.size:
        hx = x[hinge_b, 0] - x[hinge_a, 0]
        hy = x[hinge_b, 1] - x[hinge_a, 1]
        dn = np.sqrt(hx * hx + hy * hy)
        floor = (1.0 - SETTLED_HINGE_FRACTION) * radius_m
        settled = settled and float(dn.min()) >= floor
        if per_robot:
            close = dn < floor
            bad[hinge_a[close]] = True
            bad[hinge_b[close]] = True
    return bad, bool(settled)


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
