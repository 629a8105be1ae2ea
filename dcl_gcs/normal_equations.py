"""Damped Gauss-Newton normal equations of a pair-residual problem, with a fixed pattern.

Every residual row r depends on two robots i and j of n (2-D), through the row
`[-ux, -uy, ux, uy]` of its Jacobian (`u`: the scaled unit vector from i to j). The normal
matrix `J^T J` then has, per row, the 10 upper-triangle entries of a 4 x 4 outer product. The
slots of the upper triangle are computed once per set of rows (`PairNormals`), so each step
assembles `J^T J` and `J^T r` with one `np.bincount` each (a fixed summation order: the same
bits whatever the BLAS threads) and refactorizes `J^T J + diag(damp)` by sparse LDL^T
(qdldl: the approximate-minimum-degree ordering and the elimination tree are computed once,
each step only redoes the numeric factorization, single-threaded C without BLAS).

Measured at 2,000 robots (4,000 unknowns, mean degree 7 plus a UAV ranging to all):
SuperLU with MMD on A^T + A took 20-40 ms a step, this 2-8 ms (load 1-8).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from typing import Any

import numpy as np
import scipy.sparse as sp

# the 10 (row, column) pairs, row <= column, of a 4 x 4 block over (2i, 2i+1, 2j, 2j+1)
_PAIRS = [(a, b) for a in range(4) for b in range(a, 4)]


class PairNormals:
    """The normal equations of rows (i, j), each (m,) int64 in 0..n-1, i != j.

    Keep one instance while the rows stand (an LM round): the pattern of `J^T J` and the
    symbolic factorization are reused by every `solve`.
    """

    def __init__(self, n: int, i: np.ndarray, j: np.ndarray, key: bytes = b"") -> None:
        self.key = key
        self.n = n
        self.i = np.asarray(i, dtype=np.int64)
        self.j = np.asarray(j, dtype=np.int64)
        lo, hi = np.minimum(self.i, self.j), np.maximum(self.i, self.j)
        pair, row_pair = np.unique(lo * n + hi, return_inverse=True)  # sorted by (lo, hi)
        plo, phi = pair // n, pair % n
        by_col = np.lexsort((plo, phi))  # each column's pairs in row order
        below = np.bincount(phi, minlength=n)  # robots a < b sharing a block with b
        first = np.concatenate([[0], np.cumsum(below)[:-1]])
        rank = np.empty(pair.size, dtype=np.int64)
        rank[by_col] = np.arange(pair.size) - first[phi[by_col]]
        # column 2b: rows 2a, 2a+1 of each block, then 2b; column 2b+1: the same, then 2b+1
        counts = np.column_stack([2 * below + 1, 2 * below + 2]).ravel()
        indptr = np.concatenate([[0], np.cumsum(counts)])
        cx, cy = indptr[0:-1:2], indptr[1::2]  # (n,) the starts of columns 2b and 2b+1
        self.nnz = int(indptr[-1])
        indices = np.empty(self.nnz, dtype=np.int64)
        xx, xy = cx[phi] + 2 * rank, cy[phi] + 2 * rank  # slots (2a, 2b), (2a, 2b+1)
        indices[xx], indices[xx + 1] = 2 * plo, 2 * plo + 1
        indices[xy], indices[xy + 1] = 2 * plo, 2 * plo + 1
        b = np.arange(n, dtype=np.int64)
        d00, d01, d11 = cx + 2 * below, cy + 2 * below, cy + 2 * below + 1
        indices[d00], indices[d01], indices[d11] = 2 * b, 2 * b, 2 * b + 1
        self._indices = indices.astype(np.int32)
        self._indptr = indptr.astype(np.int32)
        self._diag_slot = np.column_stack([d00, d11]).ravel()
        q = row_pair.reshape(-1)
        swap = self.i > self.j
        s_xx, s_xy, s_yx, s_yy = xx[q], xy[q], xx[q] + 1, xy[q] + 1
        ends = {0: self.i, 2: self.j}
        slots = {
            (0, 2): s_xx,
            (0, 3): np.where(swap, s_yx, s_xy),
            (1, 2): np.where(swap, s_xy, s_yx),
            (1, 3): s_yy,
        }
        for c, e in ends.items():
            slots[(c, c)], slots[(c, c + 1)], slots[(c + 1, c + 1)] = d00[e], d01[e], d11[e]
        self._slot = np.concatenate([slots[ab] for ab in _PAIRS])  # (10 m,) per contribution
        self._solver: Any = None  # a qdldl.Solver once factorized

    def assemble(
        self, ux: np.ndarray, uy: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(data, g): the upper-triangle values (nnz,) of J^T J and the gradient J^T r (2n,)
        for rows whose Jacobian is [-ux, -uy, ux, uy] (each (m,)) at residuals r (m,)."""
        v = (-ux, -uy, ux, uy)
        prods = np.concatenate([v[a] * v[b] for a, b in _PAIRS])
        data = np.bincount(self._slot, weights=prods, minlength=self.nnz)
        gi = np.concatenate([2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1])
        gv = np.concatenate([-ux * r, -uy * r, ux * r, uy * r])
        g = np.bincount(gi, weights=gv, minlength=2 * self.n)
        return data, g

    def diagonal(self, data: np.ndarray) -> np.ndarray:
        """(2n,) the diagonal of the matrix whose upper-triangle values are data (nnz,)."""
        return data[self._diag_slot]

    def solve(self, data: np.ndarray, damp: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        """(2n,): (J^T J + diag(damp)) x = rhs, J^T J given by data (nnz,); None if the
        factorization fails (not positive definite enough)."""
        import qdldl

        m = data.copy()
        m[self._diag_slot] += damp
        size = 2 * self.n
        mat = sp.csc_matrix((m, self._indices, self._indptr), shape=(size, size))
        try:
            if self._solver is None:
                self._solver = qdldl.Solver(mat, upper=True)
            else:
                self._solver.update(mat, upper=True)
            x = np.asarray(self._solver.solve(rhs))
        except (RuntimeError, ValueError):
            self._solver = None
            return None
        return x if np.isfinite(x).all() else None


KEEP = 2  # patterns kept between calls (a live tick solves the same pattern twice or more)
_KEPT: OrderedDict[bytes, PairNormals] = OrderedDict()
_LOCK = threading.Lock()


def _key(n: int, i: np.ndarray, j: np.ndarray) -> bytes:
    h = hashlib.blake2b(digest_size=20)
    for part in (np.array([n, i.size], dtype=np.int64), i, j):
        h.update(np.ascontiguousarray(part, dtype=np.int64).tobytes())
    return h.digest()


def pair_normals(n: int, i: np.ndarray, j: np.ndarray) -> PairNormals:
    """The `PairNormals` of rows (i, j): one kept from an earlier call with the same rows
    (its ordering and symbolic factorization reused: the same bits as a new one, since the
    numeric factorization depends on the pattern and the values alone), else a new one.
    Hand it back with `keep` when done; a caller holds it alone meanwhile."""
    key = _key(n, i, j)
    with _LOCK:
        found = _KEPT.pop(key, None)
    return found if found is not None else PairNormals(n, i, j, key)


def keep(normals: PairNormals) -> None:
    """Keep normals for a later `pair_normals` call with the same rows (the last KEEP)."""
    with _LOCK:
        _KEPT[normals.key] = normals
        while len(_KEPT) > KEEP:
            _KEPT.popitem(last=False)
