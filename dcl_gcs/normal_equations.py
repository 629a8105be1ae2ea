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

import numpy as np
import scipy.sparse as sp

_EPS = 1e-12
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
        cols = np.column_stack([2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1])
        lo = np.concatenate([np.minimum(cols[:, a], cols[:, b]) for a, b in _PAIRS])
        hi = np.concatenate([np.maximum(cols[:, a], cols[:, b]) for a, b in _PAIRS])
        size = 2 * n
        diag = np.arange(size, dtype=np.int64)  # every diagonal slot, so damping always lands
        key = np.concatenate([hi * size + lo, diag * size + diag])  # column-major order
        uniq, slot = np.unique(key, return_inverse=True)
        self._slot = slot[: lo.size]  # (10 m,) the slot of each contribution
        self.nnz = int(uniq.size)
        col, row = uniq // size, uniq % size
        self._indices = row.astype(np.int32)
        self._indptr = np.searchsorted(col, np.arange(size + 1)).astype(np.int32)
        self._diag_slot = np.searchsorted(uniq, diag * size + diag)
        self._solver: object | None = None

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
                self._solver.update(mat, upper=True)  # type: ignore[attr-defined]
            x = np.asarray(self._solver.solve(rhs))  # type: ignore[attr-defined]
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
