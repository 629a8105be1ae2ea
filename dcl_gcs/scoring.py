"""Accuracy of an estimate against the truth a source gave (the emulator's marked stream):
the paper's ALE and the aligned RMSE, with each robot's truth interpolated in time.

    truth = TruthTrack(); truth.add(sample) ...; scored = score(estimate, truth)
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
from dataclasses import dataclass

import numpy as np

from dcl_gcs.events import Estimate, TruthSample
from dcl_gcs.metrics import ale, ale_sampled, align_rigid

ALE_EXACT_UP_TO = 512  # robots: 261,632 pairs, about 13 ms (ale, every tick); beyond, sampled
ALE_SAMPLED_PAIRS = 1 << 18  # about the same work, whatever the swarm's size

TRUTH_TRACK = 16  # truth samples kept per robot, to interpolate in time

Sample = tuple[int, float, float]  # (t_ns, x_m, y_m)


@dataclass(frozen=True)
class Scored:
    """Accuracy of one tick's estimate against the truth (aligned_m, truth_m: robot id ->
    (x, y) in m, over the robots that have both). ale: exact up to ALE_EXACT_UP_TO robots,
    beyond it estimated from ALE_SAMPLED_PAIRS pairs (`metrics.ale_sampled`: about 0.2%),
    so that scoring a 10,000-robot tick takes tens of ms, not seconds."""

    t_ns: int
    tick: int
    ale: float
    rmse_m: float
    aligned_m: dict[int, tuple[float, float]]
    truth_m: dict[int, tuple[float, float]]


def _time(sample: Sample) -> int:
    return sample[0]


class TruthTrack:
    """Each robot's latest truth and its last TRUTH_TRACK samples."""

    def __init__(self) -> None:
        self.latest: dict[int, tuple[float, float]] = {}
        self._tracks: dict[int, deque[Sample]] = {}
        self._unordered: set[int] = set()  # tracks whose samples came out of time order

    def __contains__(self, robot_id: object) -> bool:
        return robot_id in self.latest

    def add(self, ev: TruthSample) -> None:
        self.latest[ev.robot_id] = (ev.x_m, ev.y_m)
        track = self._tracks.get(ev.robot_id)
        if track is None:
            track = self._tracks[ev.robot_id] = deque(maxlen=TRUTH_TRACK)
        elif ev.t_ns < track[-1][0]:
            self._unordered.add(ev.robot_id)
        track.append((ev.t_ns, ev.x_m, ev.y_m))

    def clear(self) -> None:
        self.latest.clear()
        self._tracks.clear()
        self._unordered.clear()

    def at(self, robot_id: int, t_ns: int) -> tuple[float, float]:
        """A robot's truth at `t_ns`, interpolated between the samples around it (the
        nearest end sample outside them): a held 1 Hz sample overstates a mover's error.
        KeyError for a robot without truth."""
        track = self._tracks.get(robot_id)
        if not track:
            return self.latest[robot_id]
        if robot_id in self._unordered:
            before, after = _around_unordered(track, t_ns)
        else:  # in time order: the last sample at or before t_ns, the first after it
            k = bisect_right(track, t_ns, key=_time)
            before = track[k - 1] if k > 0 else None
            after = track[k] if k < len(track) else None
        if before is None or after is None:
            end = before if before is not None else after
            return (end[1], end[2]) if end is not None else self.latest[robot_id]
        w = (t_ns - before[0]) / (after[0] - before[0])
        return (before[1] + w * (after[1] - before[1]), before[2] + w * (after[2] - before[2]))


def _around_unordered(track: deque[Sample], t_ns: int) -> tuple[Sample | None, Sample | None]:
    """The last sample (in arrival order) at or before t_ns, the first one after it."""
    before = after = None
    for sample in track:
        if sample[0] <= t_ns:
            before = sample
        elif after is None:
            after = sample
    return before, after


def score(est: Estimate, truth: TruthTrack) -> Scored | None:
    """ALE and aligned RMSE over the robots that have both an estimate and a truth (None
    below 3); the truth taken when the tick's newest range was received (the estimate's
    epoch), interpolated between truth samples."""
    ids = [r for r in est.robot_ids if r in truth.latest]
    if len(ids) < 3:
        return None
    t_ref = est.newest_report_ns if est.newest_report_ns >= 0 else est.t_ns
    index = {r: k for k, r in enumerate(est.robot_ids)}
    e = est.position_m[[index[r] for r in ids]]
    at = truth.at
    truth_m = {r: at(r, t_ref) for r in ids}
    t = np.array([truth_m[r] for r in ids])
    aligned = align_rigid(t, e)
    err = aligned - t  # as metrics.aligned_rmse, without aligning twice
    return Scored(
        t_ns=est.t_ns,
        tick=est.tick,
        ale=ale(t, e) if len(ids) <= ALE_EXACT_UP_TO else ale_sampled(t, e, ALE_SAMPLED_PAIRS),
        rmse_m=float(np.sqrt(np.mean(np.sum(err * err, axis=1)))),
        aligned_m={r: (float(x), float(y)) for r, (x, y) in zip(ids, aligned, strict=True)},
        truth_m=truth_m,
    )
