"""The stream's lean form (`/api/v1/stream?format=columns`), what the console page reads: one
tick as columns (flat arrays of numbers, positions rounded to a micrometre), and the sensing
graph's edges only when they changed or once every `edges_every_s` of tick time (null in
between: the client keeps the last ones). At 200 robots and 1,426 edges that is about 12 kB a
tick instead of 69 kB, and far cheaper to parse. Its JSON Schema: `api.models.TickColumns`
(`GET /api/v1/stream/schema?format=columns`).

The default form (`api.views.TickMessage`) is unchanged for every other consumer.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from api.shaping import STATUSES, robot_extras

if TYPE_CHECKING:
    from dcl_gcs.engine import EdgeTable
    from dcl_gcs.events import Estimate
    from dcl_gcs.scoring import Scored

DECIMALS = 6  # positions and std in m: a micrometre, far below what a map or table shows


def _rounded(values: np.ndarray) -> list[float | None]:
    """(n,) floats rounded to DECIMALS; None where not finite (JSON has no Infinity)."""
    out: list[float | None] = np.round(np.asarray(values, dtype=float), DECIMALS).tolist()
    finite = np.isfinite(values)
    if not finite.all():
        for k in np.flatnonzero(~finite):
            out[int(k)] = None
    return out


def _placed(ids: np.ndarray, xy: np.ndarray) -> dict[str, list[Any]]:
    """Points (m, 2) of robots ids (m,) as columns."""
    return {"ids": ids.tolist(), "x_m": _rounded(xy[:, 0]), "y_m": _rounded(xy[:, 1])}


class ColumnStream:
    """Builds each tick's columns message; remembers the edges it last sent (one instance per
    hub: every columns client is handed the same string)."""

    def __init__(self, edges_every_s: float = 1.0) -> None:
        self.edges_every_ns = int(edges_every_s * 1e9)
        self._pairs: np.ndarray | None = None  # (m, 2) robot ids of the edges last sent
        self._edges_t_ns = 0

    def _edges_due(self, pairs: np.ndarray, t_ns: int) -> bool:
        age_ns = t_ns - self._edges_t_ns
        changed = self._pairs is None or not np.array_equal(pairs, self._pairs)
        due = changed or not 0 <= age_ns < self.edges_every_ns
        if due:
            self._pairs, self._edges_t_ns = pairs, t_ns
        return due

    def message(
        self,
        est: Estimate,
        score: Scored | None,
        up: Mapping[int, bool],
        edges: EdgeTable,
    ) -> str:
        """The JSON text of one tick; `up`: link state by robot id (absent: up); edges: the
        engine's, read as arrays (no object per edge)."""
        ids = est.robot_ids
        known = np.asarray(ids, dtype=np.int64)
        keep = np.isin(edges.a, known) & np.isin(edges.b, known)
        pairs = np.column_stack([edges.a[keep], edges.b[keep]]).astype(np.int64)
        status, std = robot_extras(est)
        n = len(ids)
        pos = np.asarray(est.position_m, dtype=float).reshape(-1, 2)
        flat = pairs.ravel().tolist() if self._edges_due(pairs, est.t_ns) else None
        return json.dumps(
            {
                "type": "tick",
                "format": "columns",
                "t_ns": est.t_ns,
                "tick": est.tick,
                "method": est.method,
                "iterations": est.iterations,
                "residual_m": float(est.residual_m),
                "ale": None if score is None else score.ale,
                "rmse_m": None if score is None else score.rmse_m,
                "ids": list(ids),
                "x_m": _rounded(pos[:, 0]),
                "y_m": _rounded(pos[:, 1]),
                "std_m": [None if v is None else round(v, DECIMALS) for v in std]
                if len(std) == n
                else None,
                "status": [s if s in STATUSES else None for s in status]
                if len(status) == n
                else None,
                "up": [bool(up.get(r, True)) for r in ids],
                "uav": list(est.uav_ids),
                "edges": flat,
                "aligned": None if score is None else _placed(score.robot_ids, score.aligned),
                "truth": None if score is None else _placed(score.robot_ids, score.truth),
            }
        )
