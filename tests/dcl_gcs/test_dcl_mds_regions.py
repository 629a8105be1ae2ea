"""The regional restart an engine's ticks remember (`RestartMemo`): a region refused while
unchanged is not tested again; a change of its terms, or RETEST_EVERY solves, tests it."""

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from dcl_gcs import dcl_mds, dcl_mds_regions
from dcl_gcs.methods import build_problem, get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import measured_graph

ROBOT = 11


@pytest.fixture
def swarm():
    sc = make_scenario("random", 80, radius_m=0.3, noise_std_m=0.01, seed=4)
    p = build_problem(measured_graph(sc), get_method("dcl-mds"), SolverConfig(), sc.radius_m)
    folded = sc.truth_m.copy()
    folded[ROBOT] = [5.0, -4.0]  # far off: its region gains by the DV start
    return sc, p, folded


def _tested(monkeypatch) -> list[int]:
    calls: list[int] = []
    real = dcl_mds_regions.costs_on

    def counted(*a: Any) -> Any:
        calls.append(1)
        return real(*a)

    monkeypatch.setattr(dcl_mds_regions, "costs_on", counted)
    return calls


def _without_an_edge_of(p, robot: int):
    """p with one of robot's measured ground edges dropped."""
    drop = np.flatnonzero(~p.gated & ((p.edge_i == robot) | (p.edge_j == robot)))
    drop = drop[p.target_m[drop] <= p.radius_m][0]
    keep = np.arange(p.n_edges) != drop
    fields = ("edge_i", "edge_j", "target_m", "gain", "gated", "emitter_edge")
    return replace(p, **{f: getattr(p, f)[keep] for f in fields})


def test_a_refused_region_waits_for_a_change_of_its_terms(swarm, monkeypatch):
    sc, p, folded = swarm
    top = dcl_mds.topology(p)
    bad = dcl_mds_regions.unsettled(top, folded)
    assert bad[ROBOT] and bad.mean() < dcl_mds_regions.REGIONAL_FRACTION
    # without a memo the folded robot's region takes the DV start
    assert (
        np.linalg.norm(dcl_mds_regions.restart_regions(top, folded, bad)[ROBOT] - folded[ROBOT]) > 1
    )
    memo = dcl_mds_regions.RestartMemo()
    tested = _tested(monkeypatch)
    # at the truth the same regions are refused (their DV start costs more) ...
    assert np.array_equal(dcl_mds_regions.restart_regions(top, sc.truth_m, bad, memo), sc.truth_m)
    assert tested and memo.refused
    # ... and, unchanged, not tested again: the folded robot stays where it is
    tested.clear()
    memo.solves += 1
    assert np.array_equal(dcl_mds_regions.restart_regions(top, folded, bad, memo), folded)
    assert not tested
    # one of its edges gone: its region is tested again and restarted
    fewer = dcl_mds.topology(_without_an_edge_of(p, ROBOT))
    x = dcl_mds_regions.restart_regions(fewer, folded, bad, memo)
    assert tested and np.linalg.norm(x[ROBOT] - sc.truth_m[ROBOT]) < sc.radius_m


def test_a_refusal_expires_after_retest_every_solves(swarm):
    sc, p, folded = swarm
    top = dcl_mds.topology(p)
    bad = dcl_mds_regions.unsettled(top, folded)
    memo = dcl_mds_regions.RestartMemo()
    dcl_mds_regions.restart_regions(top, sc.truth_m, bad, memo)
    memo.solves += dcl_mds_regions.RETEST_EVERY - 1
    assert np.array_equal(dcl_mds_regions.restart_regions(top, folded, bad, memo), folded)
    memo.solves += 1
    x = dcl_mds_regions.restart_regions(top, folded, bad, memo)
    assert np.linalg.norm(x[ROBOT] - sc.truth_m[ROBOT]) < sc.radius_m


def test_a_first_solve_with_a_memo_has_the_bits_of_one_without(swarm):
    """The memo changes nothing until a region has been refused; a chunk's deferred edge
    weights are the eager ones."""
    _, p, folded = swarm
    cfg = SolverConfig(iterations=10)
    plain = dcl_mds.solve(p, folded, cfg, 10)
    kept = dcl_mds.solve(p, folded, cfg, 10, {})
    assert np.array_equal(kept.estimate_m, plain.estimate_m)
    assert kept.residual_m == plain.residual_m
    weights = kept.weights()
    assert kept.edge_weight is None and weights is not None and plain.edge_weight is not None
    assert np.array_equal(weights, plain.edge_weight)


def test_region_keys_follow_robots_and_terms_not_ranges(swarm):
    _, p, _ = swarm
    top = dcl_mds.topology(p)
    members = np.array([3, 5, ROBOT, 20])
    label = np.array([0, 0, 1, 1])
    keys = dcl_mds_regions.region_keys(top, members, label, 2)
    again = dcl_mds.topology(replace(p, target_m=p.target_m * 1.01))  # re-measured ranges
    assert np.array_equal(dcl_mds_regions.region_keys(again, members, label, 2), keys)
    fewer = dcl_mds.topology(_without_an_edge_of(p, ROBOT))
    changed = dcl_mds_regions.region_keys(fewer, members, label, 2)
    assert changed[0] == keys[0] and changed[1] != keys[1]
