"""The large swarm's status a slice at a time: after one graph pass and every slice, the
same statuses as the whole assessment; robots the pass did not see wait for the next one."""

import numpy as np

from dcl_gcs import engine as engine_module
from dcl_gcs.engine import STATUS_EVERY, EngineConfig, Localizer
from dcl_gcs.events import RangeReport
from dcl_gcs.localizability import AMBIGUOUS, UNLOCALIZABLE, assess_problem
from dcl_gcs.methods import get_method
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.staggered_status import advance_status
from dcl_gcs.trials import scenario_problem

SLICES = STATUS_EVERY - 1


def _sparse_swarm(seed: int = 4):
    """400 robots near the rigidity threshold: some of low degree, whose mirrors are cheap."""
    sc = make_scenario("random", 400, 20.0, 1.5, 0.05, "boundary", seed=seed)
    problem = scenario_problem(sc, get_method("dcl-mds"), SolverConfig())
    rng = np.random.default_rng(seed)
    x = sc.truth_m + 0.05 * rng.standard_normal(sc.truth_m.shape)
    return sc, problem, x


def test_a_pass_and_every_slice_give_the_whole_assessment():
    sc, problem, x = _sparse_swarm()
    ids = tuple(range(1, sc.n_nodes + 1))
    whole = assess_problem(problem, x, sc.emitter, 0.05, refine=False, groups=False).status
    state = None
    for phase in range(SLICES + 1):
        state = advance_status(state, phase, SLICES, problem, x, ids, sc.emitter, 0.05)
    assert state is not None and state.statuses(ids) == whole
    assert whole.count(AMBIGUOUS) >= 3 and whole.count(UNLOCALIZABLE) >= 1  # not trivial
    # before the slices ran, nothing was tested: no robot is ambiguous yet
    fresh = advance_status(None, 0, SLICES, problem, x, ids, sc.emitter, 0.05)
    assert AMBIGUOUS not in fresh.statuses(ids)


def test_new_robots_wait_for_the_next_pass_and_flags_follow_ids():
    sc, problem, x = _sparse_swarm()
    ids = tuple(range(1, sc.n_nodes + 1))
    state = None
    for phase in range(SLICES + 1):
        state = advance_status(state, phase, SLICES, problem, x, ids, sc.emitter, 0.05)
    assert state is not None
    before = dict(zip(ids, state.statuses(ids), strict=True))
    later = (*ids, 9999)
    shown = dict(zip(later, state.statuses(later), strict=True))
    assert shown[9999] == UNLOCALIZABLE and all(shown[r] == before[r] for r in ids)
    # a slice is not tested while the robots differ from the pass's ...
    flip = state.flip.copy()
    assert advance_status(state, 1, SLICES, problem, x, later, sc.emitter, 0.05).flip is state.flip
    assert np.array_equal(state.flip, flip)
    # ... and the next pass carries each robot's flag over by id, in the new order
    order = ids[::-1]
    moved = advance_status(state, 0, SLICES, problem, x, order, sc.emitter, 0.05)
    assert np.array_equal(moved.flip, flip[::-1])


def test_an_unchanged_graph_keeps_its_rigidity():
    sc, problem, x = _sparse_swarm()
    ids = tuple(range(1, sc.n_nodes + 1))
    first = advance_status(None, 0, SLICES, problem, x, ids, sc.emitter, 0.05, topology="g1")
    again = advance_status(first, 0, SLICES, problem, x, ids, sc.emitter, 0.05, topology="g1")
    assert again is first
    other = advance_status(first, 0, SLICES, problem, x, ids, sc.emitter, 0.05, topology="g2")
    assert other is not first and other.topology == "g2"


def test_a_heaped_estimate_makes_every_tested_robot_ambiguous():
    sc, problem, _ = _sparse_swarm()
    ids = tuple(range(1, sc.n_nodes + 1))
    heap = np.random.default_rng(0).uniform(0.0, 1.0, sc.truth_m.shape)
    whole = assess_problem(problem, heap, sc.emitter, 0.05, refine=False, groups=False).status
    state = None
    for phase in range(SLICES + 1):
        state = advance_status(state, phase, SLICES, problem, heap, ids, sc.emitter, 0.05)
    assert state is not None and state.statuses(ids) == whole
    rigid = [s for s, r in zip(whole, state.rigidity.rigid, strict=True) if r]
    assert rigid.count(AMBIGUOUS) == len(rigid) - 1  # all but the UAV


def test_the_engine_assesses_a_large_swarm_by_slices(monkeypatch):
    """The engine from STATUS_LAZY_FROM robots (lowered here): statuses for every robot from
    the first tick, the slices' ambiguous robots appearing within STATUS_EVERY ticks."""
    monkeypatch.setattr(engine_module, "STATUS_LAZY_FROM", 100)
    sc, problem, _ = _sparse_swarm()
    eng = Localizer(EngineConfig(radius_m=1.5, method="dcl-mds"))
    eng.add_robot(sc.emitter + 1, is_uav=True)
    keep = ~problem.gated
    for a, b, z in zip(
        problem.edge_i[keep], problem.edge_j[keep], problem.target_m[keep], strict=True
    ):
        eng.add_range(RangeReport(0, int(a) + 1, int(b) + 1, float(z), 0.05))
    seen = []
    for t in range(STATUS_EVERY + 1):
        est = eng.step(20, t * 100_000_000)
        assert len(est.status) == sc.n_nodes
        seen.append(est.status.count(AMBIGUOUS))
    assert eng._staggered is not None  # the sliced path ran
    assert seen[-1] >= 1
