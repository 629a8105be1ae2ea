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
