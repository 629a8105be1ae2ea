"""Accuracy of an estimate against the truth a source gave (the emulator's marked stream):
the paper's ALE and the aligned RMSE, with each robot's truth interpolated in time.

    truth = TruthTrack(); truth.add(sample) ...; scored = score(estimate, truth)

The truth is held as arrays (a ring of TRUTH_TRACK samples per robot), so that scoring a
10,000-robot tick is a few array passes, not a lookup per robot.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from dcl_gcs.events import Estimate, TruthSample
from dcl_gcs.metrics import ALE_BLOCK_PAIRS, ale, ale_sampled, align_rigid, pairwise_distances

ALE_EXACT_UP_TO = 512  # robots: 261,632 pairs, about 13 ms (ale, every tick); beyond, sampled
ALE_SAMPLED_PAIRS = 1 << 18  # about the same work, whatever the swarm's size

TRUTH_TRACK = 16  # truth samples kept per robot, to interpolate in time
# robots scored per second of session time, at most: every tick up to 1,000 robots at 10 Hz,
# once a second at 10,000 (a 10,000-robot score is a few ms on a quiet core, tens loaded)
SCORED_ROBOTS_PER_S = 10_000


def score_interval_ns(robots: int) -> int:
    """The least session time between two scores of an estimate of `robots` robots."""
    return robots * 1_000_000_000 // SCORED_ROBOTS_PER_S


@dataclass(frozen=True, eq=False)
class Scored:
    """Accuracy of one tick's estimate against the truth, over the robots that have both:
    robot_ids (m,), aligned (m, 2) the estimate rigidly aligned onto the truth, truth (m, 2),
    m. ale: exact up to ALE_EXACT_UP_TO robots, beyond it estimated from ALE_SAMPLED_PAIRS
    pairs (`metrics.ale_sampled`: about 0.2%), so that scoring a 10,000-robot tick takes a
    few ms, not seconds. aligned_m and truth_m (robot id -> (x, y)) are built when read."""

    t_ns: int
    tick: int
    ale: float
    rmse_m: float
    robot_ids: np.ndarray = field(repr=False)
    aligned: np.ndarray = field(repr=False)
    truth: np.ndarray = field(repr=False)

    @cached_property
    def aligned_m(self) -> dict[int, tuple[float, float]]:
        return _by_id(self.robot_ids, self.aligned)

    @cached_property
    def truth_m(self) -> dict[int, tuple[float, float]]:
        return _by_id(self.robot_ids, self.truth)


def _by_id(ids: np.ndarray, xy: np.ndarray) -> dict[int, tuple[float, float]]:
    return {r: (x, y) for r, (x, y) in zip(ids.tolist(), xy.tolist(), strict=True)}


class TruthTrack:
    """Each robot's last TRUTH_TRACK samples, in arrays: a row per robot, a ring of
    samples in arrival order per row."""

    def __init__(self) -> None:
        self._row: dict[int, int] = {}
        self._t = np.zeros((0, TRUTH_TRACK), dtype=np.int64)  # (rows, TRUTH_TRACK) ns
        self._x = np.zeros((0, TRUTH_TRACK))  # m
        self._y = np.zeros((0, TRUTH_TRACK))  # m
        self._n = np.zeros(0, dtype=np.int64)  # samples received per row
        self.generation = 0  # bumped by clear(): rows handed out before mean nothing now

    def __contains__(self, robot_id: object) -> bool:
        return robot_id in self._row

    def __len__(self) -> int:
        return len(self._row)

    def add(self, ev: TruthSample) -> None:
        row = self._row.get(ev.robot_id)
        if row is None:
            row = self._row[ev.robot_id] = len(self._row)
            if row >= len(self._n):
                self._grow(max(64, 2 * len(self._n)))
        n = int(self._n[row])
        k = n % TRUTH_TRACK
        self._t[row, k] = ev.t_ns
        self._x[row, k] = ev.x_m
        self._y[row, k] = ev.y_m
        self._n[row] = n + 1

    def _grow(self, rows: int) -> None:
        extra = rows - len(self._n)
        self._t = np.concatenate([self._t, np.zeros((extra, TRUTH_TRACK), dtype=np.int64)])
        self._x = np.concatenate([self._x, np.zeros((extra, TRUTH_TRACK))])
        self._y = np.concatenate([self._y, np.zeros((extra, TRUTH_TRACK))])
        self._n = np.concatenate([self._n, np.zeros(extra, dtype=np.int64)])

    def clear(self) -> None:
        self._row.clear()
        self._n[:] = 0
        self.generation += 1

    def rows(self, robot_ids: tuple[int, ...]) -> np.ndarray:
        """(n,) each robot's row, -1 for a robot without truth."""
        get = self._row.get
        return np.fromiter((get(r, -1) for r in robot_ids), dtype=np.int64, count=len(robot_ids))

    def at(self, robot_id: int, t_ns: int) -> tuple[float, float]:
        """A robot's truth at `t_ns` (as `at_rows`). KeyError for a robot without truth."""
        x, y = self.at_rows(np.array([self._row[robot_id]]), t_ns)[0].tolist()
        return (x, y)

    def at_rows(self, rows: np.ndarray, t_ns: int) -> np.ndarray:
        """(m, 2) the truth of `rows` (m,) at `t_ns`, interpolated between the last sample
        received at or before it and the first received after it (the nearest end sample
        outside them): a held 1 Hz sample overstates a mover's error. For a track in time
        order these are the samples around t_ns."""
        t, n = self._t[rows], self._n[rows]
        slot = np.arange(TRUTH_TRACK)
        valid = slot < np.minimum(n, TRUTH_TRACK)[:, None]
        rank = (slot[None, :] - n[:, None]) % TRUTH_TRACK  # 0: the oldest sample kept
        before, after = valid & (t <= t_ns), valid & (t > t_ns)
        kb = np.argmax(np.where(before, rank, -1), axis=1)
        ka = np.argmin(np.where(after, rank, TRUTH_TRACK), axis=1)
        has_b, has_a = before.any(axis=1), after.any(axis=1)
        kb = np.where(has_b, kb, ka)  # only after: that end sample
        ka = np.where(has_a, ka, kb)  # only before: that end sample
        m = np.arange(len(rows))
        tb, ta = t[m, kb], t[m, ka]
        xb, xa = self._x[rows, kb], self._x[rows, ka]
        yb, ya = self._y[rows, kb], self._y[rows, ka]
        both = has_b & has_a
        span = np.where(both, ta - tb, 1)
        w = np.where(both, (t_ns - tb) / span, 0.0)
        out = np.empty((len(rows), 2))
        out[:, 0] = np.where(both, xb + w * (xa - xb), xb)
        out[:, 1] = np.where(both, yb + w * (ya - yb), yb)
        return out


class Scorer:
    """Scores estimates against a TruthTrack, keeping the rows of the latest robot ids (a
    live swarm keeps its robots from one tick to the next)."""

    def __init__(self, truth: TruthTrack) -> None:
        self.truth = truth
        self._key: tuple[tuple[int, ...], int, int] | None = None
        self._rows = np.zeros(0, dtype=np.int64)
        self._truth: tuple[np.ndarray, np.ndarray] | None = None

    def due(self, est: Estimate, last: Scored | None) -> bool:
        """Whether `est` is to be scored, `last` being the latest score (see
        SCORED_ROBOTS_PER_S; in session time, so a replay scores the same ticks)."""
        if last is None:
            return True
        age = est.t_ns - last.t_ns
        return not 0 <= age < score_interval_ns(len(est.robot_ids))

    def __call__(self, est: Estimate) -> Scored | None:
        key = (est.robot_ids, len(self.truth), self.truth.generation)
        if self._key is None or self._key != key:
            self._key, self._rows = key, self.truth.rows(est.robot_ids)
        return _score(est, self.truth, self._rows, self._truth_distances)

    def _truth_distances(self, truth_m: np.ndarray) -> np.ndarray | None:
        """`pairwise_distances(truth_m)`, kept while the truth stands still (the same
        bits: computed from equal positions), None where `ale` blocks its rows."""
        if truth_m.shape[0] * truth_m.shape[0] > ALE_BLOCK_PAIRS:
            return None
        last = self._truth
        if last is None or not np.array_equal(last[0], truth_m):
            last = self._truth = (truth_m.copy(), pairwise_distances(truth_m))
        return last[1]


def score(est: Estimate, truth: TruthTrack) -> Scored | None:
    """ALE and aligned RMSE over the robots that have both an estimate and a truth (None
    below 3); the truth taken when the tick's newest range was received (the estimate's
    epoch), interpolated between truth samples."""
    return _score(est, truth, truth.rows(est.robot_ids))


def _score(
    est: Estimate,
    truth: TruthTrack,
    rows: np.ndarray,
    truth_distances: Callable[[np.ndarray], np.ndarray | None] | None = None,
) -> Scored | None:
    has = rows >= 0
    m = int(np.count_nonzero(has))
    if m < 3:
        return None
    t_ref = est.newest_report_ns if est.newest_report_ns >= 0 else est.t_ns
    e = np.asarray(est.position_m, dtype=float)
    if m < len(rows):
        e, rows = e[has], rows[has]
    t = truth.at_rows(rows, t_ref)
    aligned = align_rigid(t, e)
    err = aligned - t  # as metrics.aligned_rmse, without aligning twice
    ids = np.asarray(est.robot_ids, dtype=np.int64)
    return Scored(
        t_ns=est.t_ns,
        tick=est.tick,
        ale=ale(t, e, None if truth_distances is None else truth_distances(t))
        if m <= ALE_EXACT_UP_TO
        else ale_sampled(t, e, ALE_SAMPLED_PAIRS),
        rmse_m=float(np.sqrt(np.mean(np.sum(err * err, axis=1)))),
        robot_ids=ids if m == len(ids) else ids[has],
        aligned=aligned,
        truth=t,
    )
