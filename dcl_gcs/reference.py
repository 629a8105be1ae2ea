"""A literal pure-Python transcription of the synchronous step, edge by edge.

Slow on purpose: the vectorised kernel (`dcl_gcs.solver.step_sync`) is tested against it,
and `benchmarks/` times both.
"""

from __future__ import annotations

from dcl_gcs.solver import Problem


def step_sync_loop(pos: list[list[float]], p: Problem) -> list[list[float]]:
    """One synchronous iteration over lists. pos: n lists [x, y]; returns new lists."""
    n = p.n_nodes
    gx, gy, curv = [0.0] * n, [0.0] * n, [0.0] * n
    r2 = p.radius_m * p.radius_m
    for e in range(p.n_edges):
        i, j = int(p.edge_i[e]), int(p.edge_j[e])
        dx = pos[j][0] - pos[i][0]
        dy = pos[j][1] - pos[i][1]
        sq = dx * dx + dy * dy
        if p.gated[e] and not sq < r2:
            continue
        zsq = float(p.target_m[e]) ** 2
        w = float(p.gain[e]) * (sq - zsq)
        c = 3.0 * sq + zsq
        gx[i] += w * dx
        gy[i] += w * dy
        gx[j] -= w * dx
        gy[j] -= w * dy
        curv[i] += c
        curv[j] += c
    return [
        [pos[k][0] + gx[k] / (curv[k] + 1e-12), pos[k][1] + gy[k] / (curv[k] + 1e-12)]
        for k in range(n)
    ]
