"""The paper's experiments as plain data: the points each figure needs, and the tasks.

A `Point` is one x value of one panel of a figure (a scenario family and the S1 gain); with
a method and a chunk of seeds it becomes a `Task`, a batch of trials run as one vectorised
problem. Nothing here runs anything, so a plan can be inspected, counted and tested alone.

Choices the paper leaves open, made here (and stated in REPORT.md):
- Formations live in the unit square (side 1.0), as the GGR threshold assumes.
- The UAV is a node of the swarm (the paper's "one of the boundary nodes"); the placement
  experiment moves it over the lattice nodes, one per distinct distance from the centre.
- The beta experiment is noise-free at R = 0.4; Theorem 1's bounds use eta = 0.05.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dcl_gcs.errors import ConfigError
from dcl_gcs.scenario import lattice_positions

EXPERIMENTS = ("beta", "uav-placement", "formation", "sparsity", "configuration", "noise", "robots")
# A task holds at most this many nodes (trials x nodes), so big swarms still split into tasks.
NODES_PER_TASK = 1000
QUICK_SEEDS = 3
QUICK_ITERATIONS = 300
DEFAULT_SEEDS = 20
DEFAULT_ITERATIONS = 2000
PAPER_RADIUS_M = 0.4
DEFAULT_BETA = 0.5


@dataclass(frozen=True)
class Point:
    """One x value of one panel: everything but the method and the seed.

    emitter: "boundary", "centre" or a node index (the UAV is a node of the swarm).
    record_every: > 0 records ALE every so many iterations (ALE-against-iteration curves).
    keep_positions: keep every node's final estimate (the qualitative formation figure).
    """

    experiment: str
    panel: str
    x_name: str
    x: float
    formation: str
    n_robots: int
    radius_m: float
    noise_std_m: float = 0.0
    emitter: str | int = "boundary"
    beta: float = DEFAULT_BETA
    record_every: int = 0
    keep_positions: bool = False


@dataclass(frozen=True)
class Experiment:
    """One figure: its points, in plotting order."""

    name: str
    title: str
    x_label: str
    points: tuple[Point, ...]


@dataclass(frozen=True)
class Task:
    """One unit of Dask work: `method` on `point` for every seed of `seeds`, batched."""

    point: Point
    method: str
    seeds: tuple[int, ...]
    alpha: float
    iterations: int
    side_m: float = 1.0


@dataclass(frozen=True)
class Plan:
    """A whole sweep: the experiments, methods, seeds and solver schedule."""

    experiments: tuple[Experiment, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    iterations: int
    alpha: float = 0.5
    quick: bool = False

    def tasks(self) -> list[Task]:
        """Every (point, method, seed chunk), in plan order."""
        out: list[Task] = []
        for exp in self.experiments:
            for point in exp.points:
                for method in self.methods:
                    for chunk in seed_chunks(self.seeds, point.n_robots):
                        out.append(Task(point, method, chunk, self.alpha, self.iterations))
        return out

    @property
    def n_trials(self) -> int:
        points = sum(len(e.points) for e in self.experiments)
        return points * len(self.methods) * len(self.seeds)


def seed_chunks(seeds: tuple[int, ...], n_robots: int) -> list[tuple[int, ...]]:
    """Split seeds into near-equal chunks of at most NODES_PER_TASK nodes each."""
    per = max(1, NODES_PER_TASK // max(n_robots, 1))
    n_chunks = math.ceil(len(seeds) / per)
    return [tuple(int(s) for s in c) for c in np.array_split(np.asarray(seeds), n_chunks)]


def parse_experiments(name: str) -> list[str]:
    """`all`, one experiment name, or a comma list; unknown names are a ConfigError."""
    names = list(EXPERIMENTS) if name.strip() == "all" else [t.strip() for t in name.split(",")]
    bad = [n for n in names if n not in EXPERIMENTS]
    if bad or not names:
        raise ConfigError(
            f"unknown experiment {', '.join(bad) or name!r}; choose from all, {', '.join(EXPERIMENTS)}"
        )
    return list(dict.fromkeys(names))


def _grid(lo: float, hi: float, step: float) -> list[float]:
    k = round((hi - lo) / step)
    return [round(lo + i * step, 10) for i in range(k + 1)]


def beta_experiment(quick: bool) -> Experiment:
    betas = [0.0, 0.5, 1.0, 1.5] if quick else _grid(0.0, 1.9, 0.1)
    pts = tuple(
        Point("beta", f"{n} robots", "beta", b, "lattice", n, PAPER_RADIUS_M, beta=b)
        for n in (25, 49)
        for b in betas
    )
    return Experiment("beta", "ALE against the S1 gain beta (R = 0.4)", "S1 gain beta", pts)


def uav_nodes(n_robots: int, side_m: float = 1.0) -> list[tuple[int, float]]:
    """(node, distance from the lattice centre, m): the lowest node at each distinct distance."""
    truth = lattice_positions(n_robots, side_m)
    dist = np.linalg.norm(truth - truth.mean(axis=0), axis=1)
    seen: dict[float, int] = {}
    for node in np.argsort(dist, kind="stable"):
        seen.setdefault(round(float(dist[node]), 9), int(node))
    return [(node, d) for d, node in seen.items()]


def uav_experiment(quick: bool) -> Experiment:
    from dcl_gcs.scenario import ggr_threshold

    pts: list[Point] = []
    for n in (25, 36):
        nodes = uav_nodes(n)
        if quick:
            nodes = [nodes[0], nodes[len(nodes) // 2], nodes[-1]]
        radius = round(ggr_threshold(n), 6)
        pts.extend(
            Point(
                "uav-placement",
                f"{n} robots, R = {radius:.3f}",
                "uav_distance_m",
                d,
                "lattice",
                n,
                radius,
                emitter=node,
            )
            for node, d in nodes
        )
    return Experiment(
        "uav-placement",
        "ALE against the UAV's distance from the centre (R at the GGR threshold)",
        "UAV distance from the formation's centre (m)",
        tuple(pts),
    )


def formation_experiment(quick: bool) -> Experiment:
    pt = Point(
        "formation",
        "R = 0.4",
        "radius_m",
        PAPER_RADIUS_M,
        "lattice",
        25,
        PAPER_RADIUS_M,
        keep_positions=True,
    )
    return Experiment("formation", "Truth and each method's aligned estimate (R = 0.4)", "", (pt,))


def sparsity_experiment(quick: bool, iterations: int) -> Experiment:
    every = max(1, iterations // 40)
    pts = tuple(
        Point("sparsity", f"R = {r}", "iteration", r, "lattice", 25, r, record_every=every)
        for r in (0.4, 0.67, 1.5)
    )
    return Experiment("sparsity", "ALE against iteration for three sensing radii", "iteration", pts)


def configuration_experiment(quick: bool) -> Experiment:
    radii = [0.4, 0.67, 1.5] if quick else _grid(0.3, 1.5, 0.1)
    pts = tuple(
        Point("configuration", shape, "radius_m", r, shape, 25, r)
        for shape in ("lattice", "random")
        for r in radii
    )
    return Experiment(
        "configuration", "ALE against R: square and random formations", "sensing radius R (m)", pts
    )


def noise_experiment(quick: bool) -> Experiment:
    stds = [0.0, 0.15, 0.3] if quick else _grid(0.0, 0.3, 0.025)
    pts = tuple(
        Point("noise", "R = 0.4", "noise_std_m", s, "lattice", 25, PAPER_RADIUS_M, noise_std_m=s)
        for s in stds
    )
    return Experiment("noise", "ALE against range noise (R = 0.4)", "range noise std (m)", pts)


def robot_counts(max_robots: int, quick: bool) -> list[int]:
    """Square counts 9, 16, ... up to max_robots (the lattice needs a square)."""
    top = 25 if quick else max_robots
    if top < 9:
        raise ConfigError(f"--max-robots must be at least 9, got {max_robots}")
    return [k * k for k in range(3, math.isqrt(top) + 1)]


def robots_experiment(quick: bool, max_robots: int) -> Experiment:
    pts = tuple(
        Point("robots", "R = 0.4", "robots", float(n), "lattice", n, PAPER_RADIUS_M)
        for n in robot_counts(max_robots, quick)
    )
    return Experiment("robots", "ALE against robot count (R = 0.4)", "robots", pts)


def build_experiment(name: str, quick: bool, iterations: int, max_robots: int) -> Experiment:
    if name == "beta":
        return beta_experiment(quick)
    if name == "uav-placement":
        return uav_experiment(quick)
    if name == "formation":
        return formation_experiment(quick)
    if name == "sparsity":
        return sparsity_experiment(quick, iterations)
    if name == "configuration":
        return configuration_experiment(quick)
    if name == "noise":
        return noise_experiment(quick)
    if name == "robots":
        return robots_experiment(quick, max_robots)
    raise ConfigError(f"unknown experiment {name!r}; choose from all, {', '.join(EXPERIMENTS)}")


def make_plan(
    experiment: str,
    methods: list[str],
    n_seeds: int | None = None,
    first_seed: int = 0,
    quick: bool = False,
    iterations: int | None = None,
    max_robots: int = 64,
    alpha: float = 0.5,
) -> Plan:
    """The plan for `experiment` (a name, a comma list or `all`).

    Defaults: 20 seeds x 2000 iterations; quick: 3 seeds x 300 iterations and fewer points.
    """
    names = parse_experiments(experiment)
    seeds_n = n_seeds if n_seeds is not None else (QUICK_SEEDS if quick else DEFAULT_SEEDS)
    iters = (
        iterations
        if iterations is not None
        else (QUICK_ITERATIONS if quick else DEFAULT_ITERATIONS)
    )
    if seeds_n < 1:
        raise ConfigError(f"--seeds must be at least 1, got {seeds_n}")
    if first_seed < 0:
        raise ConfigError(f"--first-seed must be >= 0, got {first_seed}")
    if iters < 1:
        raise ConfigError(f"--iterations must be at least 1, got {iters}")
    if not methods:
        raise ConfigError("no method given")
    exps = tuple(build_experiment(n, quick, iters, max_robots) for n in names)
    seeds = tuple(range(first_seed, first_seed + seeds_n))
    return Plan(exps, tuple(methods), seeds, iters, alpha, quick)
