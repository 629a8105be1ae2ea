from dataclasses import replace

import numpy as np

from dcl_gcs import localizability
from dcl_gcs.graph import measure
from dcl_gcs.localizability import assess, assess_problem, components, mark_uncertain
from dcl_gcs.methods import get_method
from dcl_gcs.metrics import align_rigid
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import scenario_problem


def _edges(truth: np.ndarray, pairs: list[tuple[int, int]]):
    i = np.array([a for a, _ in pairs])
    j = np.array([b for _, b in pairs])
    return i, j, np.linalg.norm(truth[i] - truth[j], axis=1)


def test_a_connected_rigid_lattice_is_localized():
    sc = make_scenario("lattice", 25, radius_m=0.4, emitter="none")
    g = measure(sc, with_emitter=False)
    loc = assess(25, g.edge_i, g.edge_j, g.range_m, sc.truth_m, sc.radius_m)
    assert loc.all_localized and loc.counts()["localized"] == 25


def test_split_and_isolated_robots():
    # two triangles 10 m apart and one robot alone
    truth = np.array([[0, 0], [1, 0], [0, 1], [10, 10], [11, 10], [10, 11], [30, 30]], float)
    i, j, z = _edges(truth, [(0, 1), (0, 2), (1, 2), (3, 4), (3, 5), (4, 5)])
    assert components(7, i, j).tolist() == [0, 0, 0, 1, 1, 1, 2]
    loc = assess(7, i, j, z, truth, radius_m=1.5)
    assert loc.status == ("localized",) * 3 + ("split",) * 3 + ("unlocalizable",)
    # with the UAV (node 4) the second triangle is the main one
    loc = assess(7, i, j, z, truth, radius_m=1.5, uav=4)
    assert loc.status[:3] == ("split",) * 3 and loc.status[3:6] == ("localized",) * 3


def test_a_dangling_robot_is_unlocalizable():
    truth = np.array([[0, 0], [1, 0], [0, 1], [-1, -1]], float)
    i, j, z = _edges(truth, [(0, 1), (0, 2), (1, 2), (0, 3)])  # robot 3: one range only
    loc = assess(4, i, j, z, truth, radius_m=1.5)
    assert loc.status == ("localized",) * 3 + ("unlocalizable",)


def _unit_disk(truth: np.ndarray, radius_m: float):
    n = truth.shape[0]
    pairs = [
        (a, b)
        for a in range(n)
        for b in range(a + 1, n)
        if np.linalg.norm(truth[a] - truth[b]) <= radius_m
    ]
    return _edges(truth, pairs)


def test_the_unit_disk_hinge_rules_a_mirror_out():
    # robot 4 ranges to 0 and 1 only; its mirror would sit within R of 2 and 3
    truth = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.5, -1.3]], float)
    i, j, z = _unit_disk(truth, 1.5)
    loc = assess(5, i, j, z, truth, radius_m=1.5)
    assert loc.status == ("localized",) * 5 and not loc.trilaterated[4] and loc.rigid[4]


def test_a_hand_made_flip_is_ambiguous():
    # a thin rigid strip along the x axis; robot 4 above it ranges to three strip robots
    # that are nearly collinear, and its mirror below the strip is far from everyone
    strip = [[0, 0], [1, 0], [2, 0], [0.5, 0.01], [1.5, 0.01]]
    truth = np.array([*strip[:4], [0.5, 1.1], *strip[4:]], float)
    i, j, z = _unit_disk(truth, 1.3)
    assert sorted(set(i[j == 4].tolist()) | set(j[i == 4].tolist())) == [0, 1, 3]
    loc = assess(6, i, j, z, truth, radius_m=1.3, sigma_m=0.02)
    assert loc.status[4] == "ambiguous"
    assert [loc.status[k] for k in (0, 1, 3)] == ["localized"] * 3
    flipped = truth.copy()
    flipped[4] = [0.5, -1.1]
    assert assess(6, i, j, z, flipped, radius_m=1.3, sigma_m=0.02).status[4] == "ambiguous"
    # far from collinear (robot 3 moved up), the mirror costs too much: localized
    bent = truth.copy()
    bent[3] = [0.5, 0.45]
    i, j, z = _unit_disk(bent, 1.3)
    assert assess(6, i, j, z, bent, radius_m=1.3, sigma_m=0.02).status[4] == "localized"


def test_a_refined_flip_is_compared_on_the_robots_it_left_in_place():
    # one robot flipped 9 m drags a plain alignment by 9/25 m: the others must not count
    rng = np.random.default_rng(5)
    x = rng.uniform(0.0, 20.0, (25, 2))
    y = x.copy()
    y[13] += (9.0, 0.0)
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    y = y @ rot + (3.0, -2.0)  # a rigid motion of the whole configuration changes nothing
    moved = localizability._moved(x, y, 0.45)
    assert moved.tolist() == [i == 13 for i in range(25)]


def test_a_heaped_estimate_of_a_large_swarm_is_ambiguous_not_listed_pair_by_pair():
    """An unsettled start heaps robots within R of each other: no mirror can be ruled out
    there, and listing the hinge pairs would grow as n^2 (issue 14: 4 s and 1.9 GB a test
    at 10,000 robots). The settled estimate of the same swarm is assessed as before."""
    n = 4 * localizability.CROWDED_PAIRS_PER_ROBOT
    sc = make_scenario(
        "random", n, side_m=float(np.sqrt(n)), radius_m=1.5, noise_std_m=0.01, seed=2
    )
    g = measure(sc, True)
    heap = np.random.default_rng(0).uniform(0.0, 1.0, (n, 2))
    heaped = assess(n, g.edge_i, g.edge_j, g.range_m, heap, sc.radius_m)
    settled = assess(n, g.edge_i, g.edge_j, g.range_m, sc.truth_m, sc.radius_m)
    rigid = settled.rigid
    assert rigid.sum() > n // 2
    assert all(s == "ambiguous" for s, r in zip(heaped.status, heaped.rigid, strict=True) if r)
    assert sum(s == "localized" for s in settled.status) > n // 2


def _gross_range_case():
    """A 25-robot UWB-like swarm whose robot 12 has one range 3 m long (multipath), fitted
    by central's robust loss from the truth: the fit is right, the range is wrong."""
    sc = make_scenario("random", 25, side_m=20.0, radius_m=8.0, noise_std_m=0.05, seed=3)
    method = get_method("central")
    cfg = SolverConfig()
    p = scenario_problem(sc, method, cfg)
    e = int(np.flatnonzero(~p.gated & ((p.edge_i == 12) | (p.edge_j == 12)) & ~p.emitter_edge)[0])
    target = p.target_m.copy()
    target[e] += 3.0
    p = replace(p, target_m=target)
    x = method.solve(p, sc.truth_m, cfg, None).estimate_m
    return sc, p, x


def test_a_gross_range_does_not_make_its_robot_ambiguous(monkeypatch):
    sc, p, x = _gross_range_case()
    assert np.linalg.norm(align_rigid(sc.truth_m, x) - sc.truth_m, axis=1).max() < 0.2
    loc = assess_problem(p, x, uav=sc.emitter, sigma_m=0.05)
    assert loc.status[12] == "localized"
    # compared by the plain loss, a refined flip that shortens the 3 m range looks cheaper
    monkeypatch.setattr(localizability, "REFINED_LOSS", "plain")
    assert assess_problem(p, x, uav=sc.emitter, sigma_m=0.05).status[12] == "ambiguous"


def test_robots_whose_two_sigma_radius_exceeds_the_tolerance_are_uncertain():
    truth = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [10, 10]], float)
    i, j, z = _edges(truth, [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3), (0, 3)])
    loc = assess(5, i, j, z, truth, radius_m=1.5)
    assert loc.status[4] == "unlocalizable"
    std = np.array([0.01, 0.02, 0.03, 0.2, np.inf])
    marked = mark_uncertain(loc, std, sigma_m=0.1)  # tolerance 0.3 m: 2 * 0.2 is beyond it
    assert marked.status == ("localized",) * 3 + ("uncertain", "unlocalizable")
    assert mark_uncertain(loc, std, sigma_m=0.0) is loc
    assert mark_uncertain(loc, std, sigma_m=0.1, tolerance_m=0.5).status[3] == "localized"
    assert "uncertain" in localizability.STATUSES and marked.counts()["uncertain"] == 1
