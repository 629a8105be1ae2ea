"""Trials: a scenario run by a method from the seed's random start, one by one or batched.

Batching: many trials become one disjoint-union problem (node indices offset per trial), so
one vectorised iteration advances all of them. Every per-node quantity of the kernel sums
only that node's edges in the same order, so a batched trial gives bit-for-bit the
estimate it gives alone (a test holds us to it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dcl_gcs.errors import DivergenceError
from dcl_gcs.graph import RangeGraph, measure
from dcl_gcs.localizability import (
    LOCALIZED,
    TOLERANCE_SIGMAS,
    Localizability,
    assess_problem,
    mark_uncertain,
)
from dcl_gcs.methods import Method, build_problem, get_method
from dcl_gcs.metrics import ale, aligned_rmse
from dcl_gcs.scenario import Scenario
from dcl_gcs.solver import CHECK_EVERY, Problem, SolverConfig, divergence_limit, step_sync
from dcl_gcs.uncertainty import robot_std


@dataclass(frozen=True)
class TrialResult:
    """One method on one scenario. estimate_m: (n, 2); ale and rmse_m are NaN if diverged."""

    method: str
    seed: int
    estimate_m: np.ndarray
    iterations: int
    ale: float
    rmse_m: float
    diverged: bool = False


def initial_estimates(scenario: Scenario) -> np.ndarray:
    """(n, 2) random start, uniform over the formation's square; the same for every method."""
    return scenario.rng("init").uniform(0.0, scenario.side_m, size=(scenario.n_nodes, 2))


def measured_graph(scenario: Scenario) -> RangeGraph:
    """The scenario's measured ranges, the UAV's edges included where it has a UAV."""
    return measure(scenario, with_emitter=scenario.emitter is not None)


def scenario_problem(scenario: Scenario, method: Method, cfg: SolverConfig) -> Problem:
    return build_problem(measured_graph(scenario), method, cfg, scenario.radius_m)


def _result(
    method: str, scenario: Scenario, est: np.ndarray, iterations: int, diverged: bool
) -> TrialResult:
    if diverged:
        return TrialResult(method, scenario.seed, est, iterations, float("nan"), float("nan"), True)
    return TrialResult(
        method,
        scenario.seed,
        est,
        iterations,
        ale(scenario.truth_m, est),
        aligned_rmse(scenario.truth_m, est),
    )


def run_trial(scenario: Scenario, method_name: str, cfg: SolverConfig) -> TrialResult:
    """Run one trial; a diverged run raises DivergenceError."""
    method = get_method(method_name)
    problem = scenario_problem(scenario, method, cfg)
    res = method.solve(problem, initial_estimates(scenario), cfg, None)
    return _result(method_name, scenario, res.estimate_m, res.iterations, False)


def union(problems: Sequence[Problem]) -> tuple[Problem, np.ndarray]:
    """The disjoint union of problems sharing one radius, and (len+1,) node offsets.

    Ungated edges of every problem come first, then every gated (S1) edge, so the kernel
    gates one contiguous tail; each node still sums its own edges in their original order.
    """
    offsets = np.cumsum([0] + [p.n_nodes for p in problems])
    radii = {p.radius_m for p in problems}
    if len(radii) != 1:
        raise ValueError("a batch shares one sensing radius; group trials by radius")
    floors = {p.curvature_floor_m2 for p in problems}
    if len(floors) != 1:
        raise ValueError("a batch shares one curvature floor; group trials by config")

    def cat(get: Callable[[Problem, int], np.ndarray]) -> np.ndarray:
        parts = [get(p, int(o))[~p.gated] for p, o in zip(problems, offsets, strict=False)]
        parts += [get(p, int(o))[p.gated] for p, o in zip(problems, offsets, strict=False)]
        return np.concatenate(parts)

    big = Problem(
        n_nodes=int(offsets[-1]),
        edge_i=cat(lambda p, o: p.edge_i + o),
        edge_j=cat(lambda p, o: p.edge_j + o),
        target_m=cat(lambda p, o: p.target_m),
        gain=cat(lambda p, o: p.gain),
        gated=cat(lambda p, o: p.gated),
        radius_m=radii.pop(),
        curvature_floor_m2=floors.pop(),
    )
    return big, offsets


STD_MAX_ROBOTS = 1000  # robot_std is a dense pseudo-inverse: 1-2 s at 1,000 robots, 33 s at 2,000
CHUNK_EDGES = 12_000


def run_batch(
    scenarios: Sequence[Scenario],
    method_name: str,
    cfg: SolverConfig,
    on_iteration: Callable[[int, list[np.ndarray]], None] | None = None,
    record_every: int = 0,
) -> list[TrialResult]:
    """Run one method on many scenarios (one radius) as vectorised disjoint-union problems.

    Trials are grouped into chunks of about CHUNK_EDGES edges, so each chunk's arrays stay
    in cache (measured ~30% faster per trial than one union of 1,000 trials).
    A trial that diverges is reported with diverged=True and NaN figures; the others go on.
    on_iteration(it, estimates) is called at 0 and every `record_every` iterations, in
    order, with every trial's (n, 2) estimate (for ALE-over-iterations curves); a method
    that is not batchable runs trial by trial and reports only its final estimates.
    """
    method = get_method(method_name)
    if cfg.order != "synchronous" or not method.batchable:
        results = [_safe_trial(s, method_name, cfg) for s in scenarios]
        if on_iteration is not None and record_every:
            on_iteration(cfg.iterations, [r.estimate_m for r in results])
        return results
    problems = [scenario_problem(s, method, cfg) for s in scenarios]
    chunks: list[list[int]] = [[]]
    edges = 0
    for t, p in enumerate(problems):
        if chunks[-1] and edges + p.n_edges > CHUNK_EDGES:
            chunks.append([])
            edges = 0
        chunks[-1].append(t)
        edges += p.n_edges
    estimates: list[np.ndarray] = [np.empty(0)] * len(scenarios)
    diverged = np.zeros(len(scenarios), dtype=bool)
    snapshots: dict[int, list[np.ndarray]] = {}
    for chunk in chunks:
        ests, bad, snaps = _run_union(
            [scenarios[t] for t in chunk],
            [problems[t] for t in chunk],
            cfg,
            record_every if on_iteration else 0,
        )
        for t, e, d in zip(chunk, ests, bad, strict=True):
            estimates[t], diverged[t] = e, d
        for it, xs in snaps.items():
            snapshots.setdefault(it, []).extend(xs)
    if on_iteration is not None:
        for it in sorted(snapshots):
            on_iteration(it, snapshots[it])
    return [
        _result(method_name, s, est, cfg.iterations, bool(d))
        for s, est, d in zip(scenarios, estimates, diverged, strict=True)
    ]


def _run_union(
    scenarios: Sequence[Scenario], problems: Sequence[Problem], cfg: SolverConfig, record_every: int
) -> tuple[list[np.ndarray], np.ndarray, dict[int, list[np.ndarray]]]:
    big, offsets = union(problems)
    x0 = [initial_estimates(s) for s in scenarios]
    limits = np.array([divergence_limit(x, p) for x, p in zip(x0, problems, strict=True)])
    xy = np.concatenate(x0).T.copy()
    diverged = np.zeros(len(scenarios), dtype=bool)
    snaps: dict[int, list[np.ndarray]] = {}

    def split() -> list[np.ndarray]:
        return [xy[:, offsets[t] : offsets[t + 1]].T.copy() for t in range(len(scenarios))]

    if record_every:
        snaps[0] = split()
    with np.errstate(over="ignore", invalid="ignore"):
        for it in range(cfg.iterations):
            step_sync(xy, big)
            done = it + 1
            if done % CHECK_EVERY == 0 or done == cfg.iterations:
                peak = np.maximum.reduceat(np.abs(xy).max(axis=0), offsets[:-1])
                bad = ~np.isfinite(peak) | (peak > limits)
                if bad.any():
                    diverged |= bad
                    for t in np.flatnonzero(bad):  # freeze: keep NaN out of the sums
                        xy[:, offsets[t] : offsets[t + 1]] = 0.0
            if record_every and done % record_every == 0:
                snaps[done] = split()
    return split(), diverged, snaps


def _safe_trial(scenario: Scenario, method_name: str, cfg: SolverConfig) -> TrialResult:
    try:
        return run_trial(scenario, method_name, cfg)
    except DivergenceError:
        est = np.full((scenario.n_nodes, 2), np.nan)
        return _result(method_name, scenario, est, cfg.iterations, True)


def trial_localizability(
    scenario: Scenario, result: TrialResult, cfg: SolverConfig
) -> Localizability:
    """Each robot's status in a trial's estimate, on the edges its method used."""
    return trial_quality(scenario, result, cfg)[0]


def trial_quality(
    scenario: Scenario, result: TrialResult, cfg: SolverConfig
) -> tuple[Localizability, np.ndarray]:
    """Each robot's status and position std (n,) (inf where unbounded; NaN, and no robot
    `uncertain`, beyond STD_MAX_ROBOTS) in a trial's estimate, on the edges its method used;
    the range sigma is the scenario's reported one."""
    problem = scenario_problem(scenario, get_method(result.method), cfg)
    sigma = scenario.errors.reported_std_m if scenario.errors is not None else scenario.noise_std_m
    loc = assess_problem(problem, result.estimate_m, uav=scenario.emitter, sigma_m=sigma or None)
    if problem.n_nodes > STD_MAX_ROBOTS:
        return loc, np.full(problem.n_nodes, np.nan)
    scale = sigma or loc.sigma_m
    localized = np.array([s == LOCALIZED for s in loc.status])
    std = robot_std(
        problem,
        result.estimate_m,
        loc.rigid,
        sigma or None,
        candidates=localized,
        tolerance_m=TOLERANCE_SIGMAS * scale,
    )
    return mark_uncertain(loc, std, scale), std
