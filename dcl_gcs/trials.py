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
from dcl_gcs.methods import Method, build_problem, get_method
from dcl_gcs.metrics import ale, aligned_rmse
from dcl_gcs.scenario import Scenario
from dcl_gcs.solver import CHECK_EVERY, Problem, SolverConfig, divergence_limit, step_sync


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
    """The disjoint union of problems sharing one radius, and (len+1,) node offsets."""
    offsets = np.cumsum([0] + [p.n_nodes for p in problems])
    radii = {p.radius_m for p in problems}
    if len(radii) != 1:
        raise ValueError("a batch shares one sensing radius; group trials by radius")
    big = Problem(
        n_nodes=int(offsets[-1]),
        edge_i=np.concatenate([p.edge_i + o for p, o in zip(problems, offsets, strict=False)]),
        edge_j=np.concatenate([p.edge_j + o for p, o in zip(problems, offsets, strict=False)]),
        target_m=np.concatenate([p.target_m for p in problems]),
        gain=np.concatenate([p.gain for p in problems]),
        gated=np.concatenate([p.gated for p in problems]),
        radius_m=radii.pop(),
    )
    return big, offsets


def run_batch(
    scenarios: Sequence[Scenario],
    method_name: str,
    cfg: SolverConfig,
    on_iteration: Callable[[int, list[np.ndarray]], None] | None = None,
    record_every: int = 0,
) -> list[TrialResult]:
    """Run one method on many scenarios (one radius) as a single vectorised problem.

    A trial that diverges is reported with diverged=True and NaN figures; the others go on.
    on_iteration(it, estimates) is called every `record_every` iterations (and at 0) with
    each trial's (n, 2) estimate, for ALE-over-iterations curves.
    """
    method = get_method(method_name)
    if cfg.order != "synchronous" or not method.batchable:
        return [_safe_trial(s, method_name, cfg) for s in scenarios]
    problems = [scenario_problem(s, method, cfg) for s in scenarios]
    big, offsets = union(problems)
    x0 = [initial_estimates(s) for s in scenarios]
    limits = np.array([divergence_limit(x, p) for x, p in zip(x0, problems, strict=True)])
    xy = np.concatenate(x0).T.copy()
    diverged = np.zeros(len(scenarios), dtype=bool)

    def split() -> list[np.ndarray]:
        return [xy[:, offsets[t] : offsets[t + 1]].T.copy() for t in range(len(scenarios))]

    if on_iteration is not None and record_every:
        on_iteration(0, split())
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
            if on_iteration is not None and record_every and done % record_every == 0:
                on_iteration(done, split())
    return [
        _result(method_name, s, est, cfg.iterations, bool(d))
        for s, est, d in zip(scenarios, split(), diverged, strict=True)
    ]


def _safe_trial(scenario: Scenario, method_name: str, cfg: SolverConfig) -> TrialResult:
    try:
        return run_trial(scenario, method_name, cfg)
    except DivergenceError:
        est = np.full((scenario.n_nodes, 2), np.nan)
        return _result(method_name, scenario, est, cfg.iterations, True)
