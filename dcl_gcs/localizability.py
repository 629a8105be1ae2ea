"""Which robots an estimate can be trusted for: components, rigidity and flip ambiguity.

Per robot, one status:
- `localized`: in the main component (the UAV's, else the largest), reached by
  trilateration from a seed triangle (at least 3 ranges to robots already placed, so its
  position is unique given theirs), and no mirror image of it has a nearly equal cost;
- `ambiguous`: rigid with the main body, but a reflection (across the line of its
  neighbours, or the best-fit line of its component) costs less than AMBIGUITY_CHI2 more
  than the estimate (in units of the range sigma), or less: a flip the ranges do not rule out;
- `unlocalizable`: in the main component but not rigid with it (fewer than 2 ranges to the
  rigid body: it can turn), or in a component of fewer than 3 robots (isolated, a pair);
- `split`: in another component of 3 robots or more: it has a shape of its own, but its
  frame is not the swarm's;
- `uncertain` (`mark_uncertain`, given each robot's std): localized in principle, but its
  own uncertainty is larger than the tolerance (its 2-sigma radius, 2 * std_m, beyond
  TOLERANCE_SIGMAS range sigmas): a bias on one of its few ranges could move it that far
  without showing in the residuals.

Rigidity is tested by growth (a Henneberg extension: a robot with 2 ranges to a rigid body
is rigid with it), global uniqueness by trilateration growth (3 ranges), both from the
best of a few seed triangles. Both are sufficient tests of generic (global) rigidity and
cost O(edges), so the engine can run them at 1,000 robots; a rare rigid graph that needs
more than one seed (two rigid bodies joined by 3 bars) is reported `unlocalizable`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dcl_gcs.robust import rho
from dcl_gcs.settle import SETTLED_RMS_FRACTION
from dcl_gcs.solver import Problem, residual_rms

LOCALIZED = "localized"
AMBIGUOUS = "ambiguous"
UNLOCALIZABLE = "unlocalizable"
SPLIT = "split"
UNCERTAIN = "uncertain"
STATUSES = (LOCALIZED, AMBIGUOUS, UNLOCALIZABLE, SPLIT, UNCERTAIN)
TOLERANCE_SIGMAS = 3.0  # the error a user tolerates, in range sigmas (0.45 m on UWB)

AMBIGUITY_CHI2 = 9.0  # a flip costing less than a 3-sigma range residual more is ambiguous
MIN_FLIP_SIGMAS = 3.0  # a mirror image closer than this many sigmas is the same position
GROUP_FLIP_MAX_NODES = 200  # group flips (2-cuts) are tested up to this many nodes
GROUP_FLIP_MAX_SIZE = 12  # ... for groups of at most this many robots
RELAX_MAX_NODES = 100  # near-miss flips are refined by a solver up to this many nodes
RELAX_PRUNE_CHI2 = 400.0  # ... those whose unrefined cost is at most this much higher
RELAX_MAX_CANDIDATES = 16  # ... the cheapest ones first
RELAX_NFEV = 12  # LM evaluations per refinement
PAIR_FLIP_MAX_DEG = 6  # robots up to this degree try the line of every pair of neighbours
ALIGN_PASSES = 2  # re-alignments on the robots a refined flip left in place
MAX_SEEDS = 4  # seed triangles tried per main component
MIN_SIGMA_FRACTION = 1e-3  # the residual scale never goes below this fraction of R
REFINED_LOSS = "soft_l1"  # the loss refined flips are compared by (`robust_cost`)


@dataclass(frozen=True)
class Localizability:
    """status: (n,) one of STATUSES per node; component: (n,) component label;
    main: the main component's label; rigid: (n,) rigid with the main body;
    trilaterated: (n,) placed by 3 ranges; sigma_m: the residual scale used."""

    status: tuple[str, ...]
    component: np.ndarray
    main: int
    rigid: np.ndarray
    trilaterated: np.ndarray
    sigma_m: float

    def counts(self) -> dict[str, int]:
        """How many nodes have each status (every status, zeros included)."""
        return {s: sum(1 for t in self.status if t == s) for s in STATUSES}

    @property
    def all_localized(self) -> bool:
        return all(s == LOCALIZED for s in self.status)


def warm_up() -> None:
    """Import what an assessment needs (scipy.spatial, scipy.sparse.csgraph) now, so that
    the first assessment in a service tick does not pay for the imports."""
    import scipy.sparse.csgraph
    import scipy.spatial  # noqa: F401


def components(n: int, edge_i: np.ndarray, edge_j: np.ndarray) -> np.ndarray:
    """(n,) connected-component label of each node (labels in order of first node)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    ei = np.asarray(edge_i, dtype=np.int64)
    ej = np.asarray(edge_j, dtype=np.int64)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    adj = csr_matrix((np.ones(ei.size, dtype=np.int8), (ei, ej)), shape=(n, n))
    k, label = connected_components(adj, directed=False)
    first = np.full(k, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    rank = np.empty(k, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(k)
    return rank[label]


@dataclass(frozen=True)
class _Adjacency:
    """The simple graph of the edges (duplicates and self-loops dropped): node v's
    neighbours are indices[indptr[v]:indptr[v + 1]], sorted."""

    indptr: np.ndarray
    indices: np.ndarray

    @property
    def degree(self) -> np.ndarray:
        return np.diff(self.indptr)

    def of(self, v: int) -> np.ndarray:
        return self.indices[self.indptr[v] : self.indptr[v + 1]]


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """np.unique of an int array (a sort and a diff: np.unique hashes, x20 slower here)."""
    s = np.sort(a)
    return s[np.concatenate([[True], s[1:] != s[:-1]])] if s.size else s


def _neighbours(n: int, edge_i: np.ndarray, edge_j: np.ndarray) -> _Adjacency:
    """The CSR adjacency of the edges (m,) over n nodes."""
    ei = np.asarray(edge_i, dtype=np.int64)
    ej = np.asarray(edge_j, dtype=np.int64)
    off = ei != ej
    keys = _sorted_unique(np.concatenate([ei[off] * n + ej[off], ej[off] * n + ei[off]]))
    rows = keys // n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return _Adjacency(indptr, keys - rows * n)


def _grow(nb: _Adjacency, seeds: list[tuple], needs: list[int]) -> np.ndarray:
    """(k, n) bool: for each seed triangle k, the nodes reached from it by adding any node
    with needs[k] placed neighbours (the closure). All k grow together, one wave at a time
    over the flat index node * k + seed, each wave placing every node that reached its need."""
    n, k = nb.degree.size, len(seeds)
    if k == 0:
        return np.zeros((0, n), dtype=bool)
    placed = np.zeros(n * k, dtype=bool)
    count = np.zeros(n * k, dtype=np.int64)
    need = np.tile(np.asarray(needs, dtype=np.int64), n)
    wave = _sorted_unique(
        np.array([v * k + s for s, seed in enumerate(seeds) for v in seed], dtype=np.int64)
    )
    placed[wave] = True
    while wave.size:
        node, which = np.divmod(wave, k)
        starts, stops = nb.indptr[node], nb.indptr[node + 1]
        lengths = stops - starts
        pos = np.repeat(stops - np.cumsum(lengths), lengths) + np.arange(int(lengths.sum()))
        hit = nb.indices[pos] * k + np.repeat(which, lengths)
        hit = hit[~placed[hit]]
        np.add.at(count, hit, 1)  # placed neighbours of each node not yet placed
        wave = _sorted_unique(hit[count[hit] >= need[hit]])
        placed[wave] = True
    return placed.reshape(n, k).T


def _seed_triangles(nb: _Adjacency, members: np.ndarray, first: int | None) -> list[tuple]:
    """Up to MAX_SEEDS triangles of the component (members: its nodes, ascending), around
    `first` (the UAV) if given, else around its highest-degree nodes."""
    order = members[np.lexsort((members, -nb.degree[members]))].tolist()
    if first is not None:
        order = [first] + [v for v in order if v != first]
    seeds: list[tuple] = []
    for u in order:
        mine = nb.of(u)
        for v in mine.tolist():
            common = np.intersect1d(mine, nb.of(v), assume_unique=True)
            if common.size:
                seeds.append((u, v, int(common[0])))
                break
        if len(seeds) >= MAX_SEEDS:
            break
    return seeds


def _robust_sigma(x: np.ndarray, ei: np.ndarray, ej: np.ndarray, z: np.ndarray) -> float:
    if ei.size == 0:
        return 0.0
    r = np.linalg.norm(x[ej] - x[ei], axis=1) - z
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def _reflect(x: np.ndarray, base: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(n, 2) mirror images of x (n, 2) across the lines base + s * direction (n, 2)."""
    u = direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-300)
    rel = x - base
    return base + 2.0 * np.einsum("ij,ij->i", rel, u)[:, None] * u - rel


def _principal_axes(
    x: np.ndarray, ei: np.ndarray, ej: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per node: (n,) neighbour count, (n, 2) neighbour centroid, (n, 2) their best-fit axis."""
    n = x.shape[0]
    src = np.concatenate([ei, ej])
    dst = np.concatenate([ej, ei])
    deg = np.bincount(src, minlength=n).astype(float)
    safe = np.maximum(deg, 1.0)
    c = (
        np.column_stack([np.bincount(src, x[dst, k], minlength=n) for k in range(2)])
        / safe[:, None]
    )
    rel = x[dst] - c[src]
    sxx = np.bincount(src, rel[:, 0] ** 2, minlength=n)
    syy = np.bincount(src, rel[:, 1] ** 2, minlength=n)
    sxy = np.bincount(src, rel[:, 0] * rel[:, 1], minlength=n)
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return deg, c, np.column_stack([np.cos(angle), np.sin(angle)])


def _distance(p: np.ndarray, i: np.ndarray, q: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(m,) |p[i] - q[j]| for p, q (n, 2), by columns (the same bits as np.linalg.norm)."""
    dx = p[i, 0] - q[j, 0]
    dy = p[i, 1] - q[j, 1]
    return np.sqrt(dx * dx + dy * dy)


def _edge_matrix(n: int, ei: np.ndarray, ej: np.ndarray) -> Any:
    """(n, n) sparse CSR matrix, nonzero at every measured edge (a, b), both ways."""
    from scipy.sparse import csr_matrix

    i = np.asarray(ei, dtype=np.int64)
    j = np.asarray(ej, dtype=np.int64)
    ones = np.ones(2 * i.size, dtype=np.int32)
    return csr_matrix((ones, (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))


def _node_costs(
    x: np.ndarray,
    moved: np.ndarray,
    ei: np.ndarray,
    ej: np.ndarray,
    z: np.ndarray,
    radius_m: float,
    sigma_m: float,
    edges: Any = None,
    tree_x: Any = None,
    nodes: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) robot i's cost (in sigma^2 units) if it alone sits at moved[i]: its squared range
    residuals plus hinge residuals (R - d) to every non-neighbour closer than R.
    edges (`_edge_matrix`) and tree_x (x's cKDTree) are built here when not given; nodes:
    only these robots' hinges are searched (the others' costs are then too low)."""
    from scipy.spatial import cKDTree

    n = x.shape[0]
    ri = _distance(x, ej, moved, ei) - z  # i moved
    rj = ri if moved is x else _distance(moved, ej, x, ei) - z  # j moved
    out = np.zeros(n)
    out += np.bincount(ei, ri * ri, minlength=n)
    out += np.bincount(ej, rj * rj, minlength=n)
    adj = _edge_matrix(n, ei, ej) if edges is None else edges
    tree = cKDTree(x) if tree_x is None else tree_x
    # the positions whose hinges are searched: moved's, or only those of `nodes`
    if nodes is not None:
        query = cKDTree(moved[nodes])
    elif moved is x:
        query = tree
    else:
        query = cKDTree(moved)
    near = query.sparse_distance_matrix(tree, radius_m, output_type="ndarray")
    a, b, d = near["i"].astype(np.int64), near["j"].astype(np.int64), near["v"]
    if nodes is not None:
        a = nodes[a]
    is_edge = np.asarray(adj[a, b]).ravel() != 0 if a.size else np.zeros(0, dtype=bool)
    hinge = (a != b) & ~is_edge
    h = radius_m - d[hinge]
    out += np.bincount(a[hinge], h * h, minlength=n)
    return out / (sigma_m * sigma_m)


def assess(
    n_nodes: int,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    range_m: np.ndarray,
    estimate_m: np.ndarray,
    radius_m: float,
    uav: int | None = None,
    sigma_m: float | None = None,
    refine: Callable[[np.ndarray], np.ndarray] | None = None,
    cost: Callable[[np.ndarray], float] | None = None,
    groups: bool = True,
) -> Localizability:
    """Each node's status for an estimate.

    edge_*: (m,) the measured edges the method used (the UAV's long edges included);
    range_m: (m,); estimate_m: (n, 2); uav: the emitter node, whose component is the main one;
    sigma_m: the range noise scale (None or 0: a robust estimate from the residuals).
    refine, cost: a local solver (configuration (n, 2) -> refined configuration) and its
    cost (half the squared range and hinge residuals, m^2); with them, near-miss flips are
    refined and compared too (up to RELAX_MAX_NODES nodes). groups: also test group flips
    (2-cuts, up to GROUP_FLIP_MAX_NODES nodes) and reflections across the line of every pair
    of neighbours (about 50 ms at 25 robots; without them about 3 ms).
    """
    n = int(n_nodes)
    ei = np.asarray(edge_i, dtype=np.int64)
    ej = np.asarray(edge_j, dtype=np.int64)
    z = np.asarray(range_m, dtype=float)
    x = np.asarray(estimate_m, dtype=float)
    if n == 0:
        empty = np.zeros(0, dtype=bool)
        return Localizability((), np.zeros(0, dtype=np.int64), 0, empty, empty, 0.0)
    r = rigidity(n, ei, ej, uav)
    comp, rigid = r.component, r.rigid
    scale = residual_scale(x, ei, ej, z, radius_m, sigma_m)
    near: list[tuple[float, np.ndarray]] | None = (
        [] if refine is not None and cost is not None and n <= RELAX_MAX_NODES else None
    )
    flip = _flip_ambiguous(x, ei, ej, z, radius_m, scale, comp, rigid, near, pairs=groups)
    if groups and n <= GROUP_FLIP_MAX_NODES:
        flip |= _group_flip_ambiguous(x, ei, ej, z, radius_m, scale, uav, comp, near)
    if near and refine is not None and cost is not None:
        flip |= _relaxed_ambiguous(x, near, refine, cost, scale) & rigid
    return Localizability(status_of(r, flip, uav), comp, r.main, rigid, r.trilaterated, scale)


@dataclass(frozen=True)
class Rigidity:
    """The graph's part of an assessment (no positions). component: (n,) labels; sizes:
    (k,) nodes per label; main: the main component's label; rigid: (n,) rigid with the
    main body; trilaterated: (n,) placed by 3 ranges."""

    component: np.ndarray
    sizes: np.ndarray
    main: int
    rigid: np.ndarray
    trilaterated: np.ndarray


def rigidity(n: int, edge_i: np.ndarray, edge_j: np.ndarray, uav: int | None) -> Rigidity:
    """Components of the edges (m,) over n nodes, and the main component's rigid body: the
    largest closure of a seed triangle (around the UAV, whose component is the main one)."""
    ei = np.asarray(edge_i, dtype=np.int64)
    ej = np.asarray(edge_j, dtype=np.int64)
    comp = components(n, ei, ej)
    sizes = np.bincount(comp, minlength=1)
    main = int(comp[uav]) if uav is not None else int(np.argmax(sizes))
    nb = _neighbours(n, ei, ej)
    members = np.flatnonzero(comp == main)
    rigid = np.zeros(n, dtype=bool)
    tri = np.zeros(n, dtype=bool)
    best: tuple[int, int] = (-1, -1)
    seeds = _seed_triangles(nb, members, uav)
    grown = _grow(nb, [t for t in seeds for _ in (2, 3)], [2, 3] * len(seeds))
    for k in range(len(seeds)):
        r2, r3 = grown[2 * k], grown[2 * k + 1]
        size = (int(r3.sum()), int(r2.sum()))
        if size > best:
            best = size
            rigid, tri = r2, r3
    return Rigidity(comp, sizes, main, rigid, tri)


def residual_scale(
    x: np.ndarray,
    ei: np.ndarray,
    ej: np.ndarray,
    z: np.ndarray,
    radius_m: float,
    sigma_m: float | None,
) -> float:
    """The scale flips are judged at: sigma_m, or a robust one from the residuals of x (n, 2)
    on the edges (m,), never below MIN_SIGMA_FRACTION of R."""
    scale = sigma_m if sigma_m else _robust_sigma(x, ei, ej, z)
    return max(float(scale), MIN_SIGMA_FRACTION * radius_m)


def status_of(r: Rigidity, flip: np.ndarray, uav: int | None) -> tuple[str, ...]:
    """Each node's status from the graph's part and the flip flags (n,)."""
    code = np.where(flip, STATUSES.index(AMBIGUOUS), STATUSES.index(LOCALIZED))
    if uav is not None:
        code[uav] = STATUSES.index(LOCALIZED)  # the UAV is the frame's origin: it cannot flip
    code[~r.rigid] = STATUSES.index(UNLOCALIZABLE)
    other = r.component != r.main
    code[other] = np.where(
        r.sizes[r.component[other]] >= 3, STATUSES.index(SPLIT), STATUSES.index(UNLOCALIZABLE)
    )
    return tuple(map(STATUSES.__getitem__, code.tolist()))


def _group_cost(
    x: np.ndarray,
    moved: np.ndarray,
    group: np.ndarray,
    ei: np.ndarray,
    ej: np.ndarray,
    z: np.ndarray,
    edge_set: set[int],
    radius_m: float,
) -> float:
    """Squared range residuals of the edges touching `group` (n,) bool plus the hinge
    residuals between the group and the others, with the group at `moved` (n, 2)."""
    touch = group[ei] | group[ej]
    r = np.linalg.norm(moved[ej[touch]] - moved[ei[touch]], axis=1) - z[touch]
    inside = np.flatnonzero(group)
    outside = np.flatnonzero(~group)
    d = np.linalg.norm(moved[inside][:, None, :] - moved[outside][None, :, :], axis=2)
    n = x.shape[0]
    a = np.minimum(inside[:, None], outside[None, :])
    b = np.maximum(inside[:, None], outside[None, :])
    close = d < radius_m
    not_edge = ~np.isin(a * n + b, np.fromiter(edge_set, dtype=np.int64, count=len(edge_set)))
    h = np.where(close & not_edge, radius_m - d, 0.0)
    return float(np.sum(r * r) + np.sum(h * h))


def _group_flip_ambiguous(
    x: np.ndarray,
    ei: np.ndarray,
    ej: np.ndarray,
    z: np.ndarray,
    radius_m: float,
    sigma_m: float,
    uav: int | None,
    comp: np.ndarray,
    near: list[tuple[float, np.ndarray]] | None = None,
) -> np.ndarray:
    """(n,) True for robots of a group that hangs on two robots (a 2-cut of the ground
    graph, or one robot and the UAV) and whose mirror image across their line costs at
    most AMBIGUITY_CHI2 more: the partial reflections that fold sparse swarms."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = x.shape[0]
    out = np.zeros(n, dtype=bool)
    lo, hi = np.minimum(ei, ej), np.maximum(ei, ej)
    edge_set = set((lo * n + hi).tolist())
    ground = np.ones(ei.size, dtype=bool) if uav is None else (ei != uav) & (ej != uav)
    gi, gj = ei[ground], ej[ground]
    lines = sorted(set(zip(gi.tolist(), gj.tolist(), strict=True)))
    if uav is not None:
        lines += [(uav, r) for r in range(n) if r != uav]
    limit = AMBIGUITY_CHI2 * sigma_m * sigma_m
    for a, b in lines:
        keep = (gi != a) & (gi != b) & (gj != a) & (gj != b)
        adj = csr_matrix((np.ones(int(keep.sum())), (gi[keep], gj[keep])), shape=(n, n))
        _, label = connected_components(adj, directed=False)
        label[[a, b]] = -1
        if uav is not None:
            label[uav] = -1
        sizes = np.bincount(label[label >= 0])
        if sizes.size < 2:
            continue
        biggest = int(np.argmax(sizes))
        u = x[b] - x[a]
        norm = float(np.linalg.norm(u))
        if norm <= 0:
            continue
        u = u / norm
        rel = x - x[a]
        mirror = x[a] + 2.0 * (rel @ u)[:, None] * u - rel
        for c in np.flatnonzero((sizes > 0) & (sizes <= GROUP_FLIP_MAX_SIZE)):
            if c == biggest:
                continue
            group = label == c
            rest = comp == comp[group][0]
            rest[[a, b]] = False
            rest &= ~group
            if not rest.any():  # the group and its line are the whole component: a gauge
                continue
            if out[group].all() or np.abs(mirror[group] - x[group]).max() <= (
                MIN_FLIP_SIGMAS * sigma_m
            ):
                continue
            moved = x.copy()
            moved[group] = mirror[group]
            now = _group_cost(x, x, group, ei, ej, z, edge_set, radius_m)
            flipped = _group_cost(x, moved, group, ei, ej, z, edge_set, radius_m)
            if flipped - now < limit:
                out[group] = True
            elif near is not None and flipped - now < RELAX_PRUNE_CHI2 * sigma_m * sigma_m:
                near.append(((flipped - now) / (sigma_m * sigma_m), moved))
    return out


def _pair_reflections(x: np.ndarray, ei: np.ndarray, ej: np.ndarray) -> list[np.ndarray]:
    """Mirror images of each robot of degree <= PAIR_FLIP_MAX_DEG across the line through
    each pair of its neighbours (two ground neighbours and the UAV make the classic flip);
    (n, 2) arrays, one per pair rank, a robot without that many pairs left in place."""
    n = x.shape[0]
    nb: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(ei.tolist(), ej.tolist(), strict=True):
        nb[a].append(b)
        nb[b].append(a)
    pairs = [
        [(p, q) for k, p in enumerate(sorted(v)) for q in sorted(v)[k + 1 :]]
        if 2 <= len(v) <= PAIR_FLIP_MAX_DEG
        else []
        for v in nb
    ]
    out = []
    for rank in range(max((len(p) for p in pairs), default=0)):
        base = x.copy()
        direction = np.zeros((n, 2))
        for i, mine in enumerate(pairs):
            if rank < len(mine):
                p, q = mine[rank]
                base[i], direction[i] = x[p], x[q] - x[p]
        cand = _reflect(x, base, direction)
        still = ~np.any(direction != 0.0, axis=1)
        cand[still] = x[still]
        out.append(cand)
    return out


CROWDED_PAIRS_PER_ROBOT = 64  # pairs closer than R, per robot, beyond which a swarm is heaped


def _crowded(
    x: np.ndarray, radius_m: float, tree_x: Any = None, nodes: np.ndarray | None = None
) -> bool:
    """True when the estimate (n, 2) puts more than CROWDED_PAIRS_PER_ROBOT robots within R
    of each robot on average: a start or a fold far from settled, where no mirror can be
    ruled out, and where the hinge pairs the flip test would list grow as n^2 (10,000 robots
    heaped in a 1 m start: 1e8 pairs, 1.9 GB and 4 s a test). Counted, not listed. Swarms
    of up to 2 * CROWDED_PAIRS_PER_ROBOT robots are always tested (cheap at any estimate).
    tree_x: x's cKDTree, built here when not given; nodes: count only their pairs (a slice
    whose robots are crowded on average: the slices' counts add up to the whole's)."""
    n = x.shape[0]
    if n <= 2 * CROWDED_PAIRS_PER_ROBOT:
        return False
    from scipy.spatial import cKDTree

    tree = cKDTree(x) if tree_x is None else tree_x
    if nodes is None:
        return bool(tree.count_neighbors(tree, radius_m) > CROWDED_PAIRS_PER_ROBOT * n)
    mine = cKDTree(x[nodes]).count_neighbors(tree, radius_m)
    return bool(mine > CROWDED_PAIRS_PER_ROBOT * len(nodes))


def _flip_ambiguous(
    x: np.ndarray,
    ei: np.ndarray,
    ej: np.ndarray,
    z: np.ndarray,
    radius_m: float,
    sigma_m: float,
    comp: np.ndarray,
    rigid: np.ndarray,
    near: list[tuple[float, np.ndarray]] | None = None,
    pairs: bool = True,
    nodes: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) True where a mirror image of the robot costs at most AMBIGUITY_CHI2 more (every
    robot, when the estimate is heaped: `_crowded`). nodes: test only these robots (sorted
    indices; the others come out False), heaped when they are crowded on average."""
    from scipy.spatial import cKDTree

    n = x.shape[0]
    tree = cKDTree(x)
    if _crowded(x, radius_m, tree, nodes):
        return np.ones(n, dtype=bool) if nodes is None else np.isin(np.arange(n), nodes)
    edges = _edge_matrix(n, ei, ej)
    now = _node_costs(x, x, ei, ej, z, radius_m, sigma_m, edges, tree, nodes)
    deg, centroid, axis = _principal_axes(x, ei, ej)
    candidates = [_reflect(x, centroid, axis)]
    # the best-fit line of each component (a near-collinear swarm folds across it)
    base = np.zeros((n, 2))
    cdir = np.zeros((n, 2))
    for c in np.unique(comp[rigid]) if rigid.any() else []:
        mine = comp == c
        pts = x[mine]
        mean = pts.mean(axis=0)
        if pts.shape[0] >= 2:
            _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
            base[mine], cdir[mine] = mean, vt[0]
    candidates.append(_reflect(x, base, cdir))
    if pairs:
        candidates.extend(_pair_reflections(x, ei, ej))
    # a robot that ranges to every other robot of its component flips the whole component
    # when it mirrors across its neighbours' line: a congruent shape, not an ambiguity
    gauge = deg >= np.bincount(comp)[comp] - 1
    out = np.zeros(n, dtype=bool)
    for cand in candidates:
        # a mirror within a few sigma of the estimate is the same position, not a flip
        moved = (np.linalg.norm(cand - x, axis=1) > MIN_FLIP_SIGMAS * sigma_m) & ~gauge
        cost = _node_costs(x, cand, ei, ej, z, radius_m, sigma_m, edges, tree, nodes)
        out |= moved & (cost - now < AMBIGUITY_CHI2) & (deg > 0)
        if near is not None:
            for i in np.flatnonzero(moved & (cost - now < RELAX_PRUNE_CHI2) & (deg > 0) & ~out):
                y = x.copy()
                y[i] = cand[i]
                near.append((float(cost[i] - now[i]), y))
    if nodes is not None:
        out &= np.isin(np.arange(n), nodes)
    return out


def flip_slice(
    problem: Problem,
    estimate_m: np.ndarray,
    r: Rigidity,
    sigma_m: float | None,
    nodes: np.ndarray,
) -> np.ndarray:
    """(n,) True where one of `nodes` (sorted indices) has a mirror image nearly as cheap:
    the engine's single-robot flip test (as `assess_problem` with refine and groups off)
    for a slice of the robots, so that a large swarm's test is spread over ticks."""
    keep = ~problem.gated
    ei, ej, z = problem.edge_i[keep], problem.edge_j[keep], problem.target_m[keep]
    x = np.asarray(estimate_m, dtype=float)
    scale = residual_scale(x, ei, ej, z, problem.radius_m, sigma_m)
    # only the slice's own edges: its robots' costs, degrees and axes are the same sums
    mine = np.zeros(problem.n_nodes, dtype=bool)
    mine[nodes] = True
    touch = mine[ei] | mine[ej]
    return _flip_ambiguous(
        x,
        ei[touch],
        ej[touch],
        z[touch],
        problem.radius_m,
        scale,
        r.component,
        r.rigid,
        pairs=False,
        nodes=nodes,
    )


def _relaxed_ambiguous(
    x: np.ndarray,
    near: list[tuple[float, np.ndarray]],
    refine: Callable[[np.ndarray], np.ndarray],
    cost: Callable[[np.ndarray], float],
    sigma_m: float,
) -> np.ndarray:
    """(n,) True for robots that a flip, once the others have followed it (`refine` from
    each near-miss flip), moves by more than MIN_FLIP_SIGMAS sigma at a cost at most
    AMBIGUITY_CHI2 above the estimate's: multi-robot flips no single reflection shows."""
    out = np.zeros(x.shape[0], dtype=bool)
    base = cost(x)
    for _, y0 in sorted(near, key=lambda c: c[0])[:RELAX_MAX_CANDIDATES]:
        y = refine(y0)
        if not np.isfinite(y).all():
            continue
        if 2.0 * (cost(y) - base) / (sigma_m * sigma_m) >= AMBIGUITY_CHI2:
            continue
        out |= _moved(x, y, MIN_FLIP_SIGMAS * sigma_m)
    return out


def _align_onto(x: np.ndarray, y: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
    """y (n, 2) moved by the best rigid motion (reflection allowed) onto x (n, 2), fitted
    on the robots `on` (n,) bool (default all)."""
    sel = np.ones(x.shape[0], dtype=bool) if on is None else on
    mx, my = x[sel].mean(axis=0), y[sel].mean(axis=0)
    u, _, vt = np.linalg.svd((y[sel] - my).T @ (x[sel] - mx))
    return np.asarray((y - my) @ (u @ vt) + mx)


def _moved(x: np.ndarray, y: np.ndarray, tol_m: float) -> np.ndarray:
    """(n,) robots of y (n, 2) farther than tol_m from x (n, 2) after a rigid alignment
    fitted on the robots that did not move (one robot flipped 9 m must not drag the
    alignment and make every other robot look moved)."""
    moved = np.linalg.norm(_align_onto(x, y) - x, axis=1) > tol_m
    for _ in range(ALIGN_PASSES):
        still = ~moved
        if still.sum() < 3:
            break
        moved = np.linalg.norm(_align_onto(x, y, still) - x, axis=1) > tol_m
    return moved


def flip_candidates(
    x_m: np.ndarray,
    edge_i: np.ndarray,
    edge_j: np.ndarray,
    range_m: np.ndarray,
    radius_m: float,
    sigma_m: float,
    uav: int | None = None,
) -> list[np.ndarray]:
    """Configurations (n, 2) that flip one robot or one hanging group of x_m (n, 2), the
    cheapest first (at most RELAX_MAX_CANDIDATES): the starts a fold repair refines."""
    n = x_m.shape[0]
    comp = components(n, edge_i, edge_j)
    near: list[tuple[float, np.ndarray]] = []
    rigid = np.ones(n, dtype=bool)
    _flip_ambiguous(x_m, edge_i, edge_j, range_m, radius_m, sigma_m, comp, rigid, near)
    if n <= GROUP_FLIP_MAX_NODES:
        _group_flip_ambiguous(x_m, edge_i, edge_j, range_m, radius_m, sigma_m, uav, comp, near)
    return [y for _, y in sorted(near, key=lambda c: c[0])[:RELAX_MAX_CANDIDATES]]


def assess_problem(
    problem: Problem,
    estimate_m: np.ndarray,
    uav: int | None = None,
    sigma_m: float | None = None,
    refine: bool = True,
    groups: bool = True,
) -> Localizability:
    """`assess` on the measured (ungated) edges of a method's Problem (groups: see
    `assess`); refine: refine
    near-miss flips with `central`'s Levenberg-Marquardt (plain loss), if the estimate is
    near its ranges (RMS residual at most R/4: an estimate still far from them has no
    alternatives worth comparing)."""
    keep = ~problem.gated
    # a converged estimate only: range residuals small against R (folds are welcome)
    refine = refine and residual_rms(estimate_m, problem) <= SETTLED_RMS_FRACTION * problem.radius_m
    if refine:
        from dcl_gcs import central
    hinge = central.non_neighbour_pairs(problem) if refine else None
    scale = 0.0  # what refined flips are compared at: the scale `assess` uses
    if refine:
        x = np.asarray(estimate_m, dtype=float)
        ei, ej, z = problem.edge_i[keep], problem.edge_j[keep], problem.target_m[keep]
        scale = max(
            float(sigma_m or _robust_sigma(x, ei, ej, z)), MIN_SIGMA_FRACTION * problem.radius_m
        )
    return assess(
        problem.n_nodes,
        problem.edge_i[keep],
        problem.edge_j[keep],
        problem.target_m[keep],
        estimate_m,
        problem.radius_m,
        uav=uav,
        sigma_m=sigma_m,
        refine=(lambda y: central.refine(problem, y, RELAX_NFEV, hinge)) if refine else None,
        cost=(lambda y: robust_cost(problem, y, scale)) if refine else None,
        groups=groups,
    )


def robust_cost(problem: Problem, x_m: np.ndarray, sigma_m: float) -> float:
    """The REFINED_LOSS cost (m^2) of x_m (n, 2) on a Problem's measured ranges and the hinges
    of its close non-neighbours: what a refined flip is compared by. By the plain cost, a
    refinement that only shortened one gross range (a 3 m multipath report) looked cheaper
    than the estimate, and every robot it moved was flagged."""
    from dcl_gcs import central

    keep = ~problem.gated
    ei, ej, z = problem.edge_i[keep], problem.edge_j[keep], problem.target_m[keep]
    x = np.asarray(x_m, dtype=float)
    r = np.linalg.norm(x[ej] - x[ei], axis=1) - z
    a, b = central.close_non_neighbours(problem, x)
    h = np.maximum(problem.radius_m - np.linalg.norm(x[b] - x[a], axis=1), 0.0)
    return float(np.sum(rho(r, REFINED_LOSS, sigma_m)) + np.sum(rho(h, REFINED_LOSS, sigma_m)))


def mark_uncertain(
    loc: Localizability, std_m: np.ndarray, sigma_m: float, tolerance_m: float | None = None
) -> Localizability:
    """`loc` with each `localized` robot whose 2-sigma radius 2 * std_m (n,) is larger than
    the tolerance (default TOLERANCE_SIGMAS * sigma_m, sigma_m the range sigma) marked
    `uncertain`. std_m is `uncertainty.robot_std` (sqrt of the covariance's trace; inf
    outside the rigid body, whose robots are not `localized` anyway). A non-positive
    tolerance, or std_m of another length, changes nothing."""
    std = np.asarray(std_m, dtype=float)
    tol = TOLERANCE_SIGMAS * sigma_m if tolerance_m is None else tolerance_m
    if not tol > 0 or std.shape != (len(loc.status),):
        return loc
    wide = 2.0 * std > tol
    status = tuple(
        UNCERTAIN if s == LOCALIZED and w else s for s, w in zip(loc.status, wide, strict=True)
    )
    return replace(loc, status=status)
