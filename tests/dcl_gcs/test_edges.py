"""The edge store and the engine's batch path: what one report at a time gives, in arrays."""

from collections.abc import Callable

import numpy as np
import pytest

from dcl_gcs.edges import MAX_ID, EdgeStore, pack_keys
from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import RangeReport


def _reports(rng: np.random.Generator, n: int, ids: int = 12) -> list[RangeReport]:
    out = []
    for _ in range(n):
        a, b = rng.choice(ids, size=2, replace=False) + 1
        t = int(rng.integers(0, 50)) * 1000  # many ties, times out of order
        out.append(RangeReport(t, int(a), int(b), float(rng.uniform(0, 2)), 0.01))
    return out


def _latest(reports: list[RangeReport]) -> dict[tuple[int, int], tuple[float, int]]:
    """The rule, one report at a time: a report not older than the edge's replaces it."""
    held: dict[tuple[int, int], tuple[float, int]] = {}
    for r in reports:
        key = (min(r.source_id, r.target_id), max(r.source_id, r.target_id))
        if key not in held or r.t_ns >= held[key][1]:
            held[key] = (r.range_m, r.t_ns)
    return held


def test_a_batch_update_keeps_what_one_at_a_time_keeps():
    rng = np.random.default_rng(5)
    store = EdgeStore()
    seen: list[RangeReport] = []
    for _ in range(20):
        batch = _reports(rng, int(rng.integers(1, 40)))
        seen += batch
        store.update(
            np.array([r.source_id for r in batch]),
            np.array([r.target_id for r in batch]),
            np.array([r.range_m for r in batch]),
            np.array([r.std_m for r in batch]),
            np.array([r.t_ns for r in batch]),
        )
        want = _latest(seen)
        got = {
            (a, b): (z, t)
            for a, b, z, t in zip(store.a, store.b, store.range_m, store.t_ns, strict=True)
        }
        assert got == want
        assert list(got) == sorted(want)  # the (a, b) order


def test_keys_sort_as_id_pairs_up_to_32_bits():
    a = np.array([MAX_ID, 1, 2, 1])
    b = np.array([0, MAX_ID, 1, 3])
    keys = pack_keys(a, b)
    pairs = sorted(zip(np.minimum(a, b), np.maximum(a, b), strict=True))
    assert [divmod(int(k), 2**32) for k in np.sort(keys)] == pairs
    with pytest.raises(ConfigError, match="robot ids"):
        pack_keys(np.array([-1]), np.array([3]))


def _run(feed: Callable[[Localizer, list[RangeReport]], None]) -> list[object]:
    """Each tick's (ids, position bytes, edges, newest report), then the kept edges."""
    loc = Localizer(EngineConfig(radius_m=0.8, seed=2))
    out: list[object] = []
    rng = np.random.default_rng(11)
    for tick in range(6):
        reps = _reports(rng, 200, ids=30)
        reps = [
            RangeReport(r.t_ns + tick * 10**8, r.source_id, r.target_id, r.range_m, r.std_m)
            for r in reps
        ]
        feed(loc, reps)
        est = loc.step(5, tick * 10**8 + 10**8)
        out.append((est.robot_ids, est.position_m.tobytes(), est.n_edges, est.newest_report_ns))
    out.append([(e.a, e.b, e.range_m, e.age_s) for e in loc.edges(10**9)])
    return out


def test_add_ranges_is_bit_identical_to_add_range_one_by_one():
    def one(loc, reps):
        for r in reps:
            loc.add_range(r)

    def batch(loc, reps):
        loc.add_ranges(reps)

    def mixed(loc, reps):
        loc.add_ranges(reps[:100])  # arrays
        for r in reps[100:110]:
            loc.add_range(r)
        loc.add_ranges(reps[110:150])  # a loop
        loc.add_ranges(reps[150:])

    ref = _run(one)
    assert _run(batch) == ref
    assert _run(mixed) == ref


@pytest.mark.parametrize("size", [2, 100])
def test_an_unusable_report_in_a_batch_changes_nothing(size):
    loc = Localizer()
    good = RangeReport(0, 1, 2, 0.3, 0.01)
    many = [good] * (size - 1)
    with pytest.raises(ConfigError, match="negative"):
        loc.add_ranges([*many, RangeReport(0, 3, 4, -1.0)])
    with pytest.raises(ConfigError, match="robot ids"):
        loc.add_ranges([*many, RangeReport(0, 3, 2**33, 1.0)])
    assert loc.robot_ids == () and loc.edges(0) == []
    loc.add_ranges([good, RangeReport(0, 2, 1, 0.5, 0.01)])
    assert [(e.a, e.b, e.range_m) for e in loc.edges(0)] == [(1, 2, 0.5)]


def test_reports_waiting_for_a_read_are_bounded(monkeypatch):
    import dcl_gcs.engine as engine

    monkeypatch.setattr(engine, "MAX_PENDING_REPORTS", 10)
    loc = Localizer()
    for k in range(25):
        loc.add_range(RangeReport(k, 1, 2, 0.1 + k / 100, 0.01))
    assert len(loc._rows) < 10  # landed in the store, not waiting
    loc.add_ranges([RangeReport(100 + k, 2, 3, 0.2, 0.01) for k in range(20)])
    assert not loc._segments
    assert [(e.a, e.b, e.range_m) for e in loc.edges(0)] == [(1, 2, 0.1 + 24 / 100), (2, 3, 0.2)]
