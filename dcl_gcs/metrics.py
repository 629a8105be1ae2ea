"""Accuracy metrics: the paper's ALE, aligned RMSE, and the anchor-free Cramér–Rao bound."""

from __future__ import annotations

import functools

import numpy as np

from dcl_gcs.graph import RangeGraph


def pairwise_distances(pos_m: np.ndarray) -> np.ndarray:
    """(n, n) Euclidean distances of (n, 2) positions (by column: the bits of the
    (n, n, 2) einsum it replaced, 5x faster at 200 robots)."""
    return _block_distances(pos_m, pos_m)


def _block_distances(rows_m: np.ndarray, pos_m: np.ndarray) -> np.ndarray:
    """(r, n) distances from each of rows_m (r, 2) to each of pos_m (n, 2)."""
    dx = rows_m[:, 0, None] - pos_m[None, :, 0]
    dy = rows_m[:, 1, None] - pos_m[None, :, 1]
    return np.sqrt(dx * dx + dy * dy)


ALE_BLOCK_PAIRS = 1 << 20  # pairs per block of rows: a few tens of MB of temporaries


def ale(truth_m: np.ndarray, estimate_m: np.ndarray, truth_d_m: np.ndarray | None = None) -> float:
    """The paper's ALE: sum over ordered pairs i != j of | |x_i - x_j| - |xh_i - xh_j| |.

    truth_m, estimate_m: (n, 2). n(n-1) terms (600 for 25 robots); the diagonal is zero.
    Summed over blocks of rows of about ALE_BLOCK_PAIRS pairs: one block (the same bits as
    one (n, n) sum) up to 1,024 robots; beyond, memory stays bounded (10,000 robots took
    two (n, n, 2) arrays, 3.2 GB, and 3.8 s at 5,000 robots). truth_d_m: the (n, n)
    `pairwise_distances(truth_m)` when the caller keeps them (a swarm that stands still)."""
    t, e = np.asarray(truth_m, dtype=float), np.asarray(estimate_m, dtype=float)
    n = t.shape[0]
    rows = max(1, ALE_BLOCK_PAIRS // max(n, 1))
    if rows >= n:
        d_t = pairwise_distances(t) if truth_d_m is None else truth_d_m
        return float(np.abs(d_t - pairwise_distances(e)).sum())
    total = 0.0
    for a in range(0, n, rows):
        d = _block_distances(t[a : a + rows], t) - _block_distances(e[a : a + rows], e)
        total += float(np.abs(d).sum())
    return total


def ale_sampled(truth_m: np.ndarray, estimate_m: np.ndarray, pairs: int, seed: int = 0) -> float:
    """`ale` estimated from `pairs` ordered pairs i != j drawn uniformly (seeded: the same
    pairs for the same n), scaled to all n(n-1): for swarms where every pair every tick is
    too much (10,000 robots: 1e8 pairs, 3.4 s). Unbiased; with 2**18 pairs its relative
    error is about 0.2% on converged and random estimates alike (tests/dcl_gcs/test_metrics.py).
    truth_m, estimate_m: (n, 2)."""
    t, e = np.asarray(truth_m, dtype=float), np.asarray(estimate_m, dtype=float)
    n = t.shape[0]
    if n < 2:
        return 0.0
    i, j = _pairs(n, pairs, seed)
    return float(np.abs(_lengths(t, i, j) - _lengths(e, i, j)).mean() * n * (n - 1))


def _lengths(pos_m: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(pairs,) |pos_i - pos_j|, gathered by column (no (pairs, 2) temporaries)."""
    x, y = pos_m[:, 0], pos_m[:, 1]
    dx, dy = x[i] - x[j], y[i] - y[j]
    return np.sqrt(dx * dx + dy * dy)


@functools.lru_cache(maxsize=4)
def _pairs(n: int, pairs: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(pairs,) i and j != i, drawn once per swarm size (a live swarm keeps its size)."""
    rng = np.random.default_rng([seed, n])
    i = rng.integers(0, n, pairs)
    return i, (i + rng.integers(1, n, pairs)) % n


def align_rigid(truth_m: np.ndarray, estimate_m: np.ndarray) -> np.ndarray:
    """The estimate moved by the best rigid motion onto the truth (reflection allowed, no
    scale): orthogonal Procrustes. Both (n, 2); returns (n, 2)."""
    mt, me = truth_m.mean(axis=0), estimate_m.mean(axis=0)
    a, b = estimate_m - me, truth_m - mt
    u, _, vt = np.linalg.svd(a.T @ b)
    return a @ (u @ vt) + mt


def aligned_rmse(truth_m: np.ndarray, estimate_m: np.ndarray) -> float:
    """RMS position error (m) after `align_rigid`."""
    err = align_rigid(truth_m, estimate_m) - truth_m
    return float(np.sqrt(np.mean(np.sum(err * err, axis=1))))


def aligned_errors(truth_m: np.ndarray, estimate_m: np.ndarray) -> np.ndarray:
    """(n,) per-robot position error (m) after `align_rigid`."""
    return np.linalg.norm(align_rigid(truth_m, estimate_m) - truth_m, axis=1)


def fisher_information(
    truth_m: np.ndarray, edge_i: np.ndarray, edge_j: np.ndarray, std_m: float
) -> np.ndarray:
    """(2n, 2n) Fisher information of range-only measurements on the given edges:
    J = sigma^-2 * A^T A, where row e of A (m, 2n) is u_ij at i and -u_ij at j."""
    n, m = truth_m.shape[0], edge_i.shape[0]
    u = truth_m[edge_i] - truth_m[edge_j]
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    rows = np.arange(m)
    a = np.zeros((m, 2 * n))
    for c in range(2):
        a[rows, 2 * edge_i + c] = u[:, c]
        a[rows, 2 * edge_j + c] = -u[:, c]
    return (a.T @ a) / (std_m * std_m)


def crlb_rmse(truth_m: np.ndarray, graph: RangeGraph, std_m: float) -> float:
    """Anchor-free Cramér–Rao bound on per-robot RMSE (m): sqrt(tr(pinv(J)) / n).

    The pseudo-inverse removes the 3 gauge freedoms (translation, rotation) that range
    measurements cannot see. Returns 0 for noise-free ranges.
    """
    if std_m <= 0:
        return 0.0
    fim = fisher_information(truth_m, graph.edge_i, graph.edge_j, std_m)
    return float(np.sqrt(np.trace(np.linalg.pinv(fim, hermitian=True)) / truth_m.shape[0]))
