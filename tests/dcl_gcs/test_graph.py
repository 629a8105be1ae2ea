import numpy as np
import pytest

from dcl_gcs.graph import RangeGraph, measure, s1_edges, zhat
from dcl_gcs.scenario import ggr_threshold, make_scenario


def test_s1_edges_on_a_path_and_zhat():
    # 0 - 1 - 2 - 3 on a line, ranges 1, 2, 3: S1 pairs (0,2) via 1 and (1,3) via 2.
    g = RangeGraph(
        4, np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([1.0, 2.0, 3.0]), np.zeros(3, bool)
    )
    s = s1_edges(g)
    assert list(zip(s.edge_i.tolist(), s.edge_k.tolist(), s.via.tolist(), strict=False)) == [
        (0, 2, 1),
        (1, 3, 2),
    ]
    assert s.zhat_m[0] == pytest.approx(((1 + 2) + np.sqrt(1 + 4)) / 2)
    assert s.zhat_m[1] == pytest.approx(((2 + 3) + np.sqrt(4 + 9)) / 2)


def test_s1_keeps_smallest_zhat_and_skips_direct_edges():
    # 0 and 3 share neighbours 1 (ranges 1, 1) and 2 (ranges 2, 2); 1-2 is a direct edge.
    g = RangeGraph(
        4,
        np.array([0, 0, 1, 2, 1]),
        np.array([1, 2, 3, 3, 2]),
        np.array([1.0, 2.0, 1.0, 2.0, 0.5]),
        np.zeros(5, bool),
    )
    s = s1_edges(g)
    pairs = dict(
        zip(
            zip(s.edge_i.tolist(), s.edge_k.tolist(), strict=False),
            zip(s.via.tolist(), s.zhat_m.tolist(), strict=False),
            strict=False,
        )
    )
    assert (1, 2) not in pairs
    assert pairs[(0, 3)] == (1, pytest.approx(zhat(np.array(1.0), np.array(1.0))))


def test_uav_long_edges_are_not_hops():
    sc = make_scenario(n_robots=25, radius_m=0.4, emitter="boundary")
    with_uav = measure(sc, with_emitter=True)
    assert with_uav.via_emitter.sum() == 24 - np.count_nonzero(
        np.linalg.norm(sc.truth_m - sc.truth_m[sc.emitter], axis=1)[np.arange(25) != sc.emitter]
        <= 0.4
    )
    a, b = s1_edges(with_uav), s1_edges(with_uav.ground())
    assert np.array_equal(a.edge_i, b.edge_i) and np.array_equal(a.zhat_m, b.zhat_m)


def test_noise_is_shared_and_identical_with_or_without_uav():
    sc = make_scenario(radius_m=0.4, noise_std_m=0.05, seed=4)
    g1, g2 = measure(sc, with_emitter=True).ground(), measure(sc, with_emitter=False)
    assert np.array_equal(g1.range_m, g2.range_m)
    true = np.linalg.norm(sc.truth_m[g2.edge_i] - sc.truth_m[g2.edge_j], axis=1)
    assert 0.02 < np.std(g2.range_m - true) < 0.08


def test_ggr_threshold_matches_paper():
    assert ggr_threshold(25) == pytest.approx(0.669, abs=5e-4)


def _same_s1(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f)) and getattr(a, f).dtype == getattr(b, f).dtype
        for f in ("edge_i", "edge_k", "via", "zhat_m")
    )


@pytest.mark.parametrize("n, radius, step", [(25, 0.4, 0.0), (300, 0.15, 0.05), (5, 0.05, 0.0)])
def test_s1_cache_gives_what_s1_edges_gives_ties_included(n, radius, step):
    from dcl_gcs.graph import RangeGraph, S1Cache, measure, s1_edges
    from dcl_gcs.scenario import make_scenario

    sc = make_scenario("random", n, radius_m=radius, noise_std_m=0.01, seed=3)
    g = measure(sc, True)
    cache = S1Cache()
    rng = np.random.default_rng(8)
    for _ in range(3):  # same topology, new ranges: the plan is reused
        z = g.range_m + rng.normal(0, 0.01, g.n_edges)
        if step:  # many equal zhat: ties go to the smallest middle node
            z = np.round(z / step) * step
        g2 = RangeGraph(g.n_nodes, g.edge_i, g.edge_j, np.abs(z), g.via_emitter)
        assert _same_s1(cache.edges(g2), s1_edges(g2))
    assert cache.rebuilds == 1
    keep = np.arange(g.n_edges) % 7 != 0  # some edges expire: found again
    g3 = RangeGraph(g.n_nodes, g.edge_i[keep], g.edge_j[keep], g.range_m[keep], g.via_emitter[keep])
    assert _same_s1(cache.edges(g3), s1_edges(g3))
    assert cache.rebuilds == (1 if keep[~g.via_emitter].all() else 2)  # ground edges only
