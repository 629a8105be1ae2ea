"""The synchronous kernel step (`solver.step_sync`) as one compiled pass (numba), optional.

The numpy step makes five sparse mat-vecs and a dozen array passes per iteration, moving
about 476 bytes per edge; this pass reads each edge once and accumulates per node. It adds
in the order the numpy step's CSR mat-vecs do (each row's entries by column: a node's
edges in edge order) and does the same IEEE operations one by one (no fast-math), so it
gives the same bits: tested in tests/dcl_gcs/test_fused_step.py. It needs edges without
self-loops (the engine's have none); otherwise, without numba, or with
DCL_GCS_KERNEL=numpy, the numpy step runs.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from typing import Any

import numpy as np

KERNEL_ENV = "DCL_GCS_KERNEL"  # "numpy" forces the numpy step


def fused_available() -> bool:
    """Whether the compiled step will run here (numba installed, not turned off), without
    importing numba (about 60 MB and a second)."""
    off = os.environ.get(KERNEL_ENV, "").lower() == "numpy"
    return not off and importlib.util.find_spec("numba") is not None


def _compile() -> Callable[..., None] | None:
    if not fused_available():
        return None
    import numba

    @numba.njit(cache=True, nogil=True, fastmath=False, boundscheck=False)
    def fused(
        x: np.ndarray,
        y: np.ndarray,
        edge_i: np.ndarray,
        edge_j: np.ndarray,
        target_sq: np.ndarray,
        gain: np.ndarray,
        gated: np.ndarray,
        gated_from: int,
        any_gated: bool,
        r2: float,
        floor: float,
        px: np.ndarray,
        py: np.ndarray,
        pc: np.ndarray,
    ) -> None:
        n = x.shape[0]
        for v in range(n):
            px[v] = 0.0
            py[v] = 0.0
            pc[v] = 0.0
        for e in range(edge_i.shape[0]):
            i = edge_i[e]
            j = edge_j[e]
            # the gather's row: its two entries in column order, summed from 0.0
            sx = 0.0
            sy = 0.0
            if i < j:
                sx += -x[i]
                sy += -y[i]
                sx += x[j]
                sy += y[j]
            else:
                sx += x[j]
                sy += y[j]
                sx += -x[i]
                sy += -y[i]
            sq = sx * sx
            sq += sy * sy
            lam = sq - target_sq[e]
            c = sq * 3.0
            c += target_sq[e]
            if gated_from >= 0:
                if e >= gated_from:
                    keep = 0.0 if sq >= r2 else 1.0
                    lam = lam * keep
                    c = c * keep
            elif any_gated and gated[e] and sq >= r2:
                lam = 0.0
                c = 0.0
            lam *= gain[e]
            fx = sx * lam
            fy = sy * lam
            # the incidence rows, each node's edges in edge order: +1 at edge_i, -1 at edge_j
            px[i] += fx
            py[i] += fy
            px[j] += -fx
            py[j] += -fy
            pc[i] += c
            pc[j] += c
        for v in range(n):
            inv_c = 1.0 / (pc[v] + floor)
            x[v] += px[v] * inv_c
            y[v] += py[v] * inv_c

    return fused


_FUSED: Any = None
_TRIED = False


def fused_kernel() -> Callable[..., None] | None:
    """The compiled step, or None (no numba, or DCL_GCS_KERNEL=numpy); compiled once."""
    global _FUSED, _TRIED
    if not _TRIED:
        _TRIED = True
        _FUSED = _compile()
    return _FUSED


def warm_up_kernel() -> None:
    """Compile the step now (a 2-node problem), so that a service's first tick does not
    wait for it (about a second; cached on disk afterwards)."""
    if fused_kernel() is None:
        return
    from dcl_gcs.solver import Problem, step_sync

    one = np.ones(1)
    p = Problem(2, np.zeros(1, np.int64), one.astype(np.int64), one, one, np.zeros(1, bool), 1.0)
    step_sync(np.zeros((2, 2)), p)


def kernel_name() -> str:
    """Which step `solver.step_sync` runs here: "fused" (numba) or "numpy"."""
    return "fused" if fused_available() else "numpy"
