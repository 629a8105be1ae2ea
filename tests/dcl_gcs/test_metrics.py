import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcl_gcs.graph import RangeGraph
from dcl_gcs.metrics import ale, aligned_rmse, crlb_rmse, fisher_information


def test_ale_counts_ordered_pairs():
    truth = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    est = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]])
    # |01| 1 -> 2 (err 1), |02| unchanged, |12| sqrt2 -> sqrt5; each pair counted twice
    expected = 2 * (1.0 + (np.sqrt(5) - np.sqrt(2)))
    assert ale(truth, est) == pytest.approx(expected)


def test_ale_has_n_times_n_minus_1_terms():
    truth = np.zeros((25, 2))
    est = np.zeros((25, 2))
    est[:, 0] = np.arange(25)  # every pair distance |i - j|
    i, j = np.meshgrid(np.arange(25), np.arange(25))
    assert ale(truth, est) == pytest.approx(np.abs(i - j).sum())
    assert np.count_nonzero(np.abs(i - j)) == 600


rigid = st.tuples(
    st.floats(-np.pi, np.pi),
    st.floats(-50, 50),
    st.floats(-50, 50),
    st.booleans(),
    st.integers(0, 10_000),
)


@settings(max_examples=60, deadline=None)
@given(rigid)
def test_rigid_motion_of_truth_leaves_ale_and_rmse_unchanged(motion):
    theta, tx, ty, flip, seed = motion
    rng = np.random.default_rng(seed)
    truth = rng.uniform(0, 1, size=(12, 2))
    est = truth + rng.normal(0, 0.1, size=truth.shape)
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    if flip:
        rot = rot @ np.diag([1.0, -1.0])
    moved = truth @ rot.T + [tx, ty]
    assert ale(moved, est) == pytest.approx(ale(truth, est), rel=1e-9, abs=1e-9)
    assert aligned_rmse(moved, est) == pytest.approx(aligned_rmse(truth, est), rel=1e-7, abs=1e-9)


def test_aligned_rmse_is_zero_for_a_reflected_copy_and_sees_scale():
    rng = np.random.default_rng(3)
    truth = rng.uniform(0, 1, size=(10, 2))
    mirrored = truth * [-1.0, 1.0] + [5.0, 2.0]
    assert aligned_rmse(truth, mirrored) < 1e-12
    assert aligned_rmse(truth, 2.0 * truth) > 0.1  # no scale allowed


def test_crlb_hand_computed_two_robots():
    # Two robots on the x axis, one range with std s: only the relative x is observable.
    # J = s^-2 [[1,0,-1,0],[0,0,0,0],[-1,0,1,0],[0,0,0,0]]; pinv has trace s^2/2 (eigen 2/s^2).
    truth = np.array([[0.0, 0.0], [1.0, 0.0]])
    g = RangeGraph(2, np.array([0]), np.array([1]), np.array([1.0]), np.array([False]))
    s = 0.1
    fim = fisher_information(truth, g.edge_i, g.edge_j, s)
    assert fim[0, 0] == pytest.approx(1 / s**2) and fim[0, 2] == pytest.approx(-1 / s**2)
    assert crlb_rmse(truth, g, s) == pytest.approx(np.sqrt((s**2 / 2) / 2))
    assert crlb_rmse(truth, g, 0.0) == 0.0


@pytest.mark.parametrize("kind", ["converged", "random"])
def test_the_sampled_ale_is_within_half_a_percent_and_repeats(kind: str) -> None:
    """Beyond ALE_EXACT_UP_TO robots a tick's ALE is estimated from a fixed sample of pairs."""
    from dcl_gcs.metrics import ale_sampled
    from dcl_gcs.scoring import ALE_SAMPLED_PAIRS

    rng = np.random.default_rng(9)
    t = rng.uniform(0, 100, (1500, 2))
    e = t + rng.normal(0, 0.05, t.shape) if kind == "converged" else rng.uniform(0, 100, t.shape)
    exact, sampled = ale(t, e), ale_sampled(t, e, ALE_SAMPLED_PAIRS)
    assert abs(sampled - exact) <= 0.005 * exact
    assert ale_sampled(t, e, ALE_SAMPLED_PAIRS) == sampled  # the same pairs every tick


def test_ale_in_blocks_is_the_one_block_sum(monkeypatch: pytest.MonkeyPatch) -> None:
    """Up to ALE_BLOCK_PAIRS pairs: one block, the bits of the (n, n) sum; beyond, blocks
    of rows (bounded memory) and the same sum to rounding."""
    from dcl_gcs import metrics

    rng = np.random.default_rng(3)
    t, e = rng.uniform(0, 10, (300, 2)), rng.uniform(0, 10, (300, 2))
    full = float(np.abs(metrics.pairwise_distances(t) - metrics.pairwise_distances(e)).sum())
    assert metrics.ale(t, e) == full
    monkeypatch.setattr(metrics, "ALE_BLOCK_PAIRS", 300 * 7)  # 7 rows a block
    assert metrics.ale(t, e) == pytest.approx(full, rel=1e-12)
