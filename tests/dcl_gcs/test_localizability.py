import hashlib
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
    assert p.emitter_edge is not None  # build_problem marks the UAV's edges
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


# --- the equality harness (issue 14): what `assess` decides, pinned --------------------------
# Each case's Localizability (statuses, components, main, rigid and trilaterated masks, the
# residual scale) is digested; the digests were made by the code before the issue-14 speed-up
# (main at d0bf595), so that a faster assessment that decides anything differently fails here.


HARNESS_MIXED = "388156385440fe53"
HARNESS_DIGESTS = {  # the code before the speed-up, on HARNESS_FORMATIONS
    "lattice-25-settled-0.05": "08745b1405a84fcd",
    "lattice-25-settled-None": "46ea0f6b818c9356",
    "lattice-25-heaped-0.05": "6d3f88cd191f93e5",
    "lattice-25-heaped-None": "21c7f8d08e3119fa",
    "lattice-25-folded-0.05": "3265b0bac3b040e2",
    "lattice-25-folded-None": "c4d6c72a79e70fec",
    "random-25-settled-0.05": "664062223a26cb54",
    "random-25-settled-None": "1b705cc9c29f6f12",
    "random-25-heaped-0.05": "f8737872ba0b07ba",
    "random-25-heaped-None": "baa755e323dcb764",
    "random-25-folded-0.05": "34fdbab5cdd6195f",
    "random-25-folded-None": "da568f9053522786",
    "random-100-settled-0.05": "f96dc98a9302b0ee",
    "random-100-settled-None": "f3681945bf0bd6fe",
    "random-100-heaped-0.05": "5c2d5eb00be43e85",
    "random-100-heaped-None": "900f4821fca1a46f",
    "random-100-folded-0.05": "fc6931b172147f1b",
    "random-100-folded-None": "38a76a9cd34b5b74",
    "lattice-400-settled-0.05": "b305e1aae907f53e",
    "lattice-400-settled-None": "82c9b20cf112146c",
    "lattice-400-heaped-0.05": "1cd8dcefd79f1a45",
    "lattice-400-heaped-None": "78f8da737a253c6a",
    "lattice-400-folded-0.05": "642335847ccc564d",
    "lattice-400-folded-None": "a5d2fcdd3ce93169",
    "random-900-settled-0.05": "087cae23bb7e974d",
    "random-900-settled-None": "a90c4f45edc59b86",
    "random-900-heaped-0.05": "ae57aff0e2615fe7",
    "random-900-heaped-None": "a24fb8902b8f556e",
    "random-900-folded-0.05": "af6fd0ff36437d58",
    "random-900-folded-None": "43a3c7f0033bec65",
    "random-2000-settled-0.05": "e87dcf1f5cc3619e",
    "random-2000-settled-None": "283ab4e63d2a86f2",
    "random-2000-heaped-0.05": "f500fd9199afe5b5",
    "random-2000-heaped-None": "7c78c26809510b90",
    "random-2000-folded-0.05": "b4afbe99b08d5f3e",
    "random-2000-folded-None": "a99a4bdd68cc5c00",
}


def _digest(loc: localizability.Localizability) -> str:
    h = hashlib.sha256()
    h.update(",".join(loc.status).encode())
    h.update(np.asarray(loc.component, dtype=np.int64).tobytes())
    h.update(str(loc.main).encode())
    h.update(np.asarray(loc.rigid, dtype=bool).tobytes())
    h.update(np.asarray(loc.trilaterated, dtype=bool).tobytes())
    h.update(repr(float(loc.sigma_m)).encode())
    return h.hexdigest()[:16]


def _mixed_graph():
    """One graph where every status but `uncertain` occurs: a rigid strip with an ambiguous
    robot (4, and 0 and 2 on the thin strip), a dangling robot (6), a split triangle (7-9), a pair (10-11), one alone (12)."""
    strip = [[0, 0], [1, 0], [2, 0], [0.5, 0.01], [0.5, 1.1], [1.5, 0.01], [2.5, 1.0]]
    others = [[10, 10], [11, 10], [10, 11], [20, 20], [21, 20], [30, 30]]
    truth = np.array(strip + others, float)
    i, j, _ = _unit_disk(truth[:6], 1.3)
    pairs = list(zip(i.tolist(), j.tolist(), strict=True))
    pairs += [(2, 6), (7, 8), (7, 9), (8, 9), (10, 11)]
    return truth, _edges(truth, pairs)


def test_every_status_occurs_in_the_mixed_graph():
    truth, (i, j, z) = _mixed_graph()
    loc = assess(13, i, j, z, truth, radius_m=1.3, sigma_m=0.02)
    assert loc.status == (
        ("ambiguous", "localized") * 3
        + ("unlocalizable",)
        + ("split",) * 3
        + ("unlocalizable",) * 3
    )
    assert loc.component.tolist() == [0] * 7 + [1] * 3 + [2] * 2 + [3]
    assert _digest(loc) == HARNESS_MIXED


def _formation_estimates(sc):
    """The scenario's settled (truth + noise), heaped (1 m square) and folded (mirrored
    across the middle line y = side / 2) estimates, seeded."""
    rng = np.random.default_rng(1)
    side = float(np.ptp(sc.truth_m[:, 1]))
    fold = sc.truth_m.copy()
    fold[:, 1] = np.abs(fold[:, 1] - side / 2)
    return {
        "settled": sc.truth_m + 0.05 * rng.standard_normal(sc.truth_m.shape),
        "heaped": rng.uniform(0.0, 1.0, sc.truth_m.shape),
        "folded": fold,
    }


HARNESS_FORMATIONS = [
    # (formation, robots, side m, radius m, seed, groups and refine)
    ("lattice", 25, 5.0, 1.5, 0, True),
    ("random", 25, 5.0, 1.5, 1, True),
    ("random", 100, 10.0, 1.2, 2, False),
    ("lattice", 400, 20.0, 1.5, 3, False),
    ("random", 900, 30.0, 1.5, 4, False),
    ("random", 2000, 44.7, 1.5, 5, False),
]


def _harness_digests() -> dict[str, str]:
    out = {}
    for form, n, side, radius, seed, extras in HARNESS_FORMATIONS:
        sc = make_scenario(form, n, side, radius, 0.05, "boundary", seed=seed)
        p = scenario_problem(sc, get_method("dcl-mds"), SolverConfig())
        for label, x in _formation_estimates(sc).items():
            for sigma in (0.05, None):
                loc = assess_problem(p, x, sc.emitter, sigma, refine=extras, groups=extras)
                out[f"{form}-{n}-{label}-{sigma}"] = _digest(loc)
    return out


def test_assessments_of_seeded_formations_are_unchanged():
    assert _harness_digests() == HARNESS_DIGESTS


def test_components_match_a_breadth_first_search():
    rng = np.random.default_rng(7)
    for n, m in ((1, 0), (50, 20), (300, 250), (1000, 1200)):
        i, j = rng.integers(0, n, m), rng.integers(0, n, m)
        label = np.full(n, -1)
        nb: list[list[int]] = [[] for _ in range(n)]
        for a, b in zip(i.tolist(), j.tolist(), strict=True):
            nb[a].append(b)
            nb[b].append(a)
        k = 0
        for s in range(n):
            if label[s] < 0:
                label[s], queue = k, [s]
                while queue:
                    for w in nb[queue.pop()]:
                        if label[w] < 0:
                            label[w] = k
                            queue.append(w)
                k += 1
        assert components(n, i, j).tolist() == label.tolist()
