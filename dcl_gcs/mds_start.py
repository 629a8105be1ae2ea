"""The MDS-MAP starts of `central`: classical MDS pieces, landmark MDS, the large-swarm start.

Every product runs in numpy's own loops (`einsum`, pairwise sums) and eigenvalue problems
of at most EIGEN_BLOCK x EIGEN_BLOCK go to LAPACK: the same bits whatever the BLAS threads
(see `dcl_gcs.central`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import shortest_path

from dcl_gcs.solver import Problem

EIGEN_BLOCK = 6  # subspace size of the MDS eigen solver (converges as (l_7 / l_2)^k)
EIGEN_MAX_ITER = 300
EIGEN_TOL = 1e-10
LANDMARKS = 32  # landmarks of landmark MDS (farthest-point choice over the graph)
_EPS = 1e-12


def measured_edges(p: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, z_m) of the measured (ungated) edges, each (m,)."""
    keep = ~p.gated
    return p.edge_i[keep], p.edge_j[keep], p.target_m[keep]


def _orthonormal(w: np.ndarray) -> np.ndarray:
    """(n, k) modified Gram-Schmidt of the columns of w (n, k); a null column becomes a unit
    vector orthogonal to the others (deterministic: the first canonical one that works)."""
    n, k = w.shape
    q = np.zeros((n, k))
    for c in range(k):
        v = w[:, c].copy()
        for _ in range(2):  # twice is enough (Kahan)
            for d in range(c):
                v -= np.sum(q[:, d] * v) * q[:, d]
        norm = float(np.sqrt(np.sum(v * v)))
        if norm <= _EPS * (1.0 + float(np.sqrt(np.sum(w * w)))):
            for e in range(n):
                v = np.zeros(n)
                v[e] = 1.0
                for d in range(c):
                    v -= q[e, d] * q[:, d]
                norm = float(np.sqrt(np.sum(v * v)))
                if norm > 0.5:
                    break
        q[:, c] = v / norm
    return q


def top_eigenvectors(b: np.ndarray, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The k largest eigenvalues (k,) and eigenvectors (n, k) of a symmetric b (n, n).

    Block subspace iteration with Rayleigh-Ritz, started from pivoted columns of b, with
    products in numpy's own loops (`einsum`, no BLAS): same bits for the same b whatever the
    BLAS threads. Stops when the top-k Ritz residual is below EIGEN_TOL * |b|.
    """
    n = b.shape[0]
    k = min(k, n)
    if n <= EIGEN_BLOCK:
        vals, vecs = np.linalg.eigh(b)  # tiny: LAPACK runs unblocked on one thread
        top = np.argsort(vals)[::-1][:k]
        return vals[top], vecs[:, top]
    p = EIGEN_BLOCK
    diag = np.diag(b).copy()
    cols = []
    energy = np.abs(diag)
    for _ in range(p):  # greedy pivots: the columns that add the most energy
        c = int(np.argmax(energy))
        cols.append(c)
        energy[c] = -np.inf
    v = _orthonormal(b[:, cols])
    scale = float(np.sqrt(np.sum(b * b))) or 1.0
    vals = np.zeros(p)
    for _ in range(EIGEN_MAX_ITER):
        w = np.einsum("ij,jk->ik", b, v)
        h = np.einsum("ik,il->kl", v, w)
        h = 0.5 * (h + h.T)
        vals, rot = np.linalg.eigh(h)  # (p, p): unblocked LAPACK
        order = np.argsort(vals)[::-1]
        vals, rot = vals[order], rot[:, order]
        ritz = np.einsum("ik,kl->il", v, rot)
        wr = np.einsum("ik,kl->il", w, rot)
        resid = wr[:, :k] - ritz[:, :k] * vals[:k]
        if float(np.sqrt(np.sum(resid * resid))) <= EIGEN_TOL * scale:
            v = ritz
            break
        v = _orthonormal(wr)
    vecs = v[:, :k].copy()
    for c in range(k):  # a sign convention, so the output is a function of b alone
        if vecs[int(np.argmax(np.abs(vecs[:, c]))), c] < 0:
            vecs[:, c] = -vecs[:, c]
    return vals[:k], vecs


def adjacency(p: Problem) -> sp.csr_matrix:
    n = p.n_nodes
    i, j, z = measured_edges(p)
    w = np.maximum(z, _EPS)  # csgraph drops explicit zeros
    return sp.csr_matrix((w, (i, j)), shape=(n, n))


def _finite(d: np.ndarray, radius_m: float) -> np.ndarray:
    """d with the distances between components set to twice the largest finite one."""
    finite = np.isfinite(d)
    big = 2.0 * float(d[finite].max()) if finite.any() else 1.0
    return np.where(finite, d, max(big, radius_m))


def landmark_mds(
    p: Problem,
    landmarks: int = LANDMARKS,
    adj: sp.csr_matrix | None = None,
    fallback: sp.csr_matrix | None = None,
    first: int = 0,
) -> np.ndarray:
    """(n, 2) landmark MDS (de Silva and Tenenbaum 2004) of the shortest-path distances:
    `landmarks` nodes picked farthest-first over the graph (from node `first`), classical
    MDS of their (l, l) distances, every node placed from its (l,) distances to them. Costs
    l Dijkstra runs and O(l n) memory instead of n of each and O(n^2).

    adj: the (n, n) weighted graph (default: every measured edge of p). fallback: a graph
    that gives the distances of the nodes adj does not reach from `first` (the landmarks
    then stay in that component)."""
    n = p.n_nodes
    adj = adjacency(p) if adj is None else adj
    rows: list[np.ndarray] = []
    picked: list[int] = []
    nearest = np.full(n, np.inf)
    k = first
    for _ in range(min(landmarks, n)):
        picked.append(k)
        row = shortest_path(adj, method="D", directed=False, indices=[k])[0]
        rows.append(row)
        nearest = np.minimum(nearest, np.where(np.isfinite(row), row, -1.0))
        nearest[picked] = -np.inf
        k = int(np.argmax(np.where(np.isfinite(nearest), nearest, -np.inf)))
        if nearest[k] <= 0:  # every node is a landmark or in another component
            unreached = [v for v in range(n) if v not in set(picked) and nearest[v] < 0]
            if not unreached or fallback is not None:
                break
            k = unreached[0]
    if fallback is not None:
        far = ~np.isfinite(rows[0])
        if far.any():
            other = shortest_path(fallback, method="D", directed=False, indices=picked)
            for row, extra in zip(rows, other, strict=True):
                row[far] = extra[far]
    d = _finite(np.array(rows), p.radius_m)  # (l, n)
    sq = d * d
    lm = sq[:, picked]  # (l, l)
    lm = 0.5 * (lm + lm.T)
    centred = lm - lm.mean(axis=0) - lm.mean(axis=1)[:, None] + lm.mean()
    vals, vecs = top_eigenvectors(-0.5 * centred, 2)
    keep = vals > _EPS
    pinv = np.zeros((2, len(picked)))
    pinv[keep] = (vecs[:, keep] / np.sqrt(vals[keep])).T
    mean = lm.mean(axis=1)
    coords = -0.5 * np.einsum("kl,ln->nk", pinv, sq - mean[:, None])
    return np.asarray(coords)


def large_start(p: Problem) -> np.ndarray:
    """(n, 2) the MDS-MAP start of a large swarm: landmark MDS of the shortest paths of
    the ground graph, landmarks in its largest component (the nodes outside it placed from
    their shortest paths over every measured edge), scaled so that its measured ground
    edges fit their ranges in least squares.

    Measured on random swarms of one robot per m^2, R 1.5 m (mean degree 7, a UAV at a
    corner ranging to all; seed 1), aligned RMSE of the start against landmark MDS over
    every edge: 2,000 robots 3.6 vs 7.2 m, 10,000 robots 8.1 vs 31.9 m (paths through the
    UAV fold that map onto a line). Shortest paths on such a sparse graph are about 1.5x
    the true distances, which the scale takes out."""
    n = p.n_nodes
    ei, ej, z = measured_edges(p)
    ground = np.ones(ei.size, dtype=bool)
    if p.emitter_edge is not None:
        ground = ~p.emitter_edge[~p.gated]
    adj = sp.csr_matrix((np.maximum(z[ground], _EPS), (ei[ground], ej[ground])), shape=(n, n))
    from scipy.sparse.csgraph import connected_components

    _, label = connected_components(adj, directed=False)
    main = int(np.argmax(np.bincount(label)))
    first = int(np.argmax(label == main))
    x = landmark_mds(p, adj=adj, fallback=adjacency(p), first=first)
    d = np.sqrt(np.sum((x[ej[ground]] - x[ei[ground]]) ** 2, axis=1))
    dd = float(np.sum(d * d))
    scale = float(np.sum(d * z[ground])) / dd if dd > 0 else 1.0
    x = x * (scale if np.isfinite(scale) and scale > 0 else 1.0)
    return _place_outside(p, x, label != main)


def _place_outside(p: Problem, x_m: np.ndarray, outside: np.ndarray) -> np.ndarray:
    """(n, 2): x_m with the robots outside the main ground component (outside: (n,) bool)
    placed from the UAV's ranges, the UAV itself multilaterated from the main component
    when it is outside. Their paths through the UAV put them far out (at 3,000 robots the
    1% of them doubled the start's RMSE); on the UAV's circle, spread over the bearings of
    the main component, they start where the swarm is."""
    ei, ej, z = measured_edges(p)
    if p.emitter_edge is None or not outside.any():
        return x_m
    emit = p.emitter_edge[~p.gated]
    if not emit.any():
        return x_m
    x = x_m.copy()
    uav = int(np.argmax(np.bincount(np.concatenate([ei[emit], ej[emit]]), minlength=p.n_nodes)))
    other = np.where(ei[emit] == uav, ej[emit], ei[emit])
    zu = z[emit]
    inside = ~outside[other]
    if outside[uav] and inside.sum() >= 3:
        x[uav] = _multilaterate(x[other[inside]], zu[inside])
    main = ~outside
    main[uav] = False
    if not main.any():
        return x
    rel = x[main] - x[uav]
    base = float(np.arctan2(np.mean(rel[:, 1]), np.mean(rel[:, 0])))
    bearing = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - base)))
    lo, hi = np.quantile(bearing, [0.05, 0.95])
    sel = outside[other] & (other != uav)
    frac = np.mod(np.arange(int(sel.sum())) * 0.6180339887498949, 1.0)  # golden spread
    ang = base + lo + frac * (hi - lo)
    x[other[sel]] = x[uav] + zu[sel, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    return x


def _multilaterate(anchors_m: np.ndarray, ranges_m: np.ndarray) -> np.ndarray:
    """(2,) the linear least-squares point at ranges_m (k,) from anchors_m (k, 2), k >= 3
    (the circle equations |u - a|^2 = r^2 minus their mean are linear in u; numpy's own
    sums, a 2 x 2 solve by hand)."""
    c = anchors_m - anchors_m.mean(axis=0)
    sq = np.sum(anchors_m * anchors_m, axis=1)
    b = 0.5 * ((sq - sq.mean()) - (ranges_m * ranges_m - np.mean(ranges_m * ranges_m)))
    a11, a12, a22 = (float(np.sum(c[:, k] * c[:, m])) for k, m in ((0, 0), (0, 1), (1, 1)))
    b1, b2 = float(np.sum(c[:, 0] * b)), float(np.sum(c[:, 1] * b))
    det = a11 * a22 - a12 * a12
    if abs(det) <= _EPS * (1.0 + a11 * a22):
        return np.asarray(anchors_m.mean(axis=0))
    return np.array([(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det])
