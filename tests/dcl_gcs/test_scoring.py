"""Scoring against truth: interpolated in time, the paper's ALE and the aligned RMSE."""

from __future__ import annotations

import numpy as np

from dcl_gcs.events import Estimate, TruthSample
from dcl_gcs.metrics import ale, aligned_rmse
from dcl_gcs.scoring import TruthTrack, score


def _track(samples: list[tuple[int, float]]) -> TruthTrack:
    truth = TruthTrack()
    for t_ns, x in samples:
        truth.add(TruthSample(t_ns, 1, x, 0.0))
    return truth


def test_truth_is_interpolated_at_the_asked_time() -> None:
    """A robot moving at 1 m/s with 1 Hz truth: its truth where it was at that time, not
    the last sample held (which overstates its error)."""
    truth = _track([(t_s * 10**9, float(t_s)) for t_s in (0, 1, 2)])
    assert truth.at(1, 1_500_000_000) == (1.5, 0.0)
    assert truth.at(1, 5 * 10**9) == (2.0, 0.0)  # beyond the samples: the nearest
    assert truth.at(1, -1) == (0.0, 0.0)


def test_samples_out_of_time_order_interpolate_as_they_arrived() -> None:
    """The last sample received at or before the time, and the first received after it
    (as a track in time order would give, when it is one)."""
    truth = _track([(0, 0.0), (2 * 10**9, 4.0), (10**9, 1.0)])
    assert truth.at(1, 500_000_000) == (1.0, 0.0)  # between the 0 s and the 2 s sample
    assert truth.at(1, 1_500_000_000) == (2.5, 0.0)  # between the 1 s and the 2 s sample


def test_score_is_the_ale_and_aligned_rmse_of_the_robots_with_truth() -> None:
    rng = np.random.default_rng(7)
    true_m = rng.uniform(0, 1, size=(5, 2))
    est_m = true_m + rng.normal(0, 0.05, size=(5, 2))
    truth = TruthTrack()
    for r in range(4):  # robot 4 has no truth: left out
        truth.add(TruthSample(0, r, float(true_m[r, 0]), float(true_m[r, 1])))
    est = Estimate(10, 3, "dcl-mds", (0, 1, 2, 3, 4), est_m, 20, 0.0, 8)
    s = score(est, truth)
    assert s is not None and set(s.truth_m) == {0, 1, 2, 3}
    assert s.ale == ale(true_m[:4], est_m[:4])
    assert s.rmse_m == aligned_rmse(true_m[:4], est_m[:4])
    assert score(est, TruthTrack()) is None


def _reference_at(samples: list[tuple[int, float, float]], t_ns: int) -> tuple[float, float]:
    """The interpolation rule spelled out on a list in arrival order (the last TRUTH_TRACK)."""
    from dcl_gcs.scoring import TRUTH_TRACK

    kept = samples[-TRUTH_TRACK:]
    before = [s for s in kept if s[0] <= t_ns]
    after = [s for s in kept if s[0] > t_ns]
    b = before[-1] if before else None
    a = after[0] if after else None
    if b is None or a is None:
        end = b if b is not None else a
        assert end is not None
        return (end[1], end[2])
    w = (t_ns - b[0]) / (a[0] - b[0])
    return (b[1] + w * (a[1] - b[1]), b[2] + w * (a[2] - b[2]))


def test_array_truth_gives_the_rule_bit_for_bit_past_the_ring_and_out_of_order() -> None:
    """Rings that wrapped (more samples than kept), samples out of time order, a robot with
    one sample: every robot's truth as the rule on its own list gives it, at many times."""
    rng = np.random.default_rng(3)
    truth = TruthTrack()
    kept: dict[int, list[tuple[int, float, float]]] = {}
    for robot in range(40):
        n = int(rng.integers(1, 40))
        times = np.sort(rng.integers(0, 10**10, n))
        if robot % 3 == 0:
            rng.shuffle(times)
        for t in times.tolist():
            x, y = rng.normal(size=2).tolist()
            truth.add(TruthSample(t, robot, x, y))
            kept.setdefault(robot, []).append((t, x, y))
    rows = truth.rows(tuple(range(40)))
    for t_ns in rng.integers(-(10**9), 11 * 10**9, 25).tolist():
        got = truth.at_rows(rows, t_ns)
        want = np.array([_reference_at(kept[r], t_ns) for r in range(40)])
        assert np.array_equal(got, want)


def test_the_kept_scorer_scores_as_score_does_and_follows_a_cleared_truth() -> None:
    from dcl_gcs.scoring import Scorer

    rng = np.random.default_rng(5)
    true_m = rng.uniform(0, 10, size=(600, 2))  # beyond ALE_EXACT_UP_TO: the sampled ALE
    truth = TruthTrack()
    for r in range(600):
        truth.add(TruthSample(0, r, float(true_m[r, 0]), float(true_m[r, 1])))
    est = Estimate(10, 3, "dcl-sparse", tuple(range(600)), true_m + 0.1, 20, 0.0, 8)
    scorer = Scorer(truth)
    a, b = scorer(est), score(est, truth)
    assert a is not None and b is not None
    assert (a.ale, a.rmse_m, a.truth_m, a.aligned_m) == (b.ale, b.rmse_m, b.truth_m, b.aligned_m)
    truth.clear()
    for r in reversed(range(600)):  # the same robots, other rows
        truth.add(TruthSample(0, r, float(true_m[r, 1]), float(true_m[r, 0])))
    c = scorer(est)
    assert c is not None and c.truth_m[7] == (float(true_m[7, 1]), float(true_m[7, 0]))


def test_a_big_swarm_is_scored_at_a_bounded_rate_of_session_time() -> None:
    from dcl_gcs.scoring import Scorer, score_interval_ns

    truth = TruthTrack()
    scorer = Scorer(truth)
    est = Estimate(0, 0, "dcl-sparse", tuple(range(10_000)), np.zeros((10_000, 2)), 20, 0.0, 8)
    last = score(Estimate(0, 0, "x", (0, 1, 2), np.eye(3, 2), 1, 0.0, 1), _three())
    assert last is not None and scorer.due(est, None)
    gap = score_interval_ns(10_000)
    assert gap == 10**9  # once a second at 10,000 robots
    assert not scorer.due(replace_t(est, gap - 1), last) and scorer.due(replace_t(est, gap), last)
    assert score_interval_ns(1000) <= 10**8  # every tick at 10 Hz up to 1,000 robots


def _three() -> TruthTrack:
    truth = TruthTrack()
    for r, (x, y) in enumerate([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]):
        truth.add(TruthSample(0, r, x, y))
    return truth


def replace_t(est: Estimate, t_ns: int) -> Estimate:
    from dataclasses import replace

    return replace(est, t_ns=t_ns)
