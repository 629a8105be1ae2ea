"""FairQueue: one flooding source cannot starve an honest one (issue 11, fair share)."""

import threading

import pytest

from bridges.fair_queue import OTHER_SOURCES, FairQueue
from dcl_gcs.errors import ConfigError


def test_items_come_out_round_robin_in_each_sources_order():
    q: FairQueue[str] = FairQueue(per_source_cap=10)
    for k in range(4):
        q.put("a", f"a{k}")
    q.put("b", "b0")
    q.put("c", "c0")
    assert q.get_batch(3, 0.0) == ["a0", "b0", "c0"]
    assert q.get_batch(10, 0.0) == ["a1", "a2", "a3"]
    assert q.depth == 0 and q.get_batch(10, 0.0) == []


def test_a_batch_cut_mid_round_resumes_with_the_sources_not_yet_served():
    q: FairQueue[int] = FairQueue(per_source_cap=10)
    for src in ("a", "b", "c"):
        for k in range(3):
            q.put(src, k)
    first = q.get_batch(2, 0.0)  # a0, b0
    second = q.get_batch(2, 0.0)  # c0, then a again
    assert first == [0, 0] and second == [0, 1]
    assert q.depth == 5


def test_a_full_source_loses_only_its_own_items_and_put_never_blocks():
    q: FairQueue[int] = FairQueue(per_source_cap=3)
    assert [q.put("flood", k) for k in range(5)] == [True, True, True, False, False]
    assert q.put("honest", 0) is True
    assert q.drops() == {"flood": 2}


def test_sources_beyond_the_limit_are_dropped_and_counted_boundedly():
    q: FairQueue[int] = FairQueue(per_source_cap=1, max_sources=2)
    q.put("a", 0)
    q.put("b", 0)
    for k in range(100):
        assert q.put(("spoofed", k), k) is False
    drops = q.drops()
    assert sum(drops.values()) == 100 and len(drops) <= 3
    assert OTHER_SOURCES in drops


def test_one_flooding_source_costs_an_honest_source_under_one_percent():
    """Deterministic rounds: the flood puts 100 items per round, the honest source 1, and
    the engine drains 10 per round (far less than offered)."""
    q: FairQueue[tuple[str, int]] = FairQueue(per_source_cap=64)
    honest_sent = 0
    got: list[tuple[str, int]] = []
    for r in range(5000):
        for k in range(100):
            q.put("flood", ("flood", r * 100 + k))
        q.put("honest", ("honest", r))
        honest_sent += 1
        got += q.get_batch(10, 0.0)
    got += q.get_batch(10_000, 0.0)
    honest_got = [k for src, k in got if src == "honest"]
    assert honest_got == list(range(honest_sent))  # every one, in order
    assert q.drops().get("honest", 0) <= honest_sent // 100
    assert q.drops()["flood"] > 0


def test_threads_flooding_do_not_starve_an_honest_source():
    q: FairQueue[int] = FairQueue(per_source_cap=256)
    stop = threading.Event()
    honest_n = 2000

    def flood(name: str) -> None:
        k = 0
        while not stop.is_set():
            q.put(name, k)
            k += 1

    floods = [threading.Thread(target=flood, args=(f"f{i}",)) for i in range(2)]
    for t in floods:
        t.start()
    try:
        for k in range(honest_n):
            q.put("honest", k)
            q.get_batch(8, 0.01)  # the engine: a small batch per honest item
        for _ in range(200):
            if not q.get_batch(1024, 0.0):
                break
    finally:
        stop.set()
        for t in floods:
            t.join()
    assert q.drops().get("honest", 0) <= honest_n // 100


def test_get_batch_waits_for_an_item_and_times_out_empty():
    q: FairQueue[int] = FairQueue(per_source_cap=1)
    threading.Timer(0.05, lambda: q.put("a", 1)).start()
    assert q.get_batch(5, 5.0) == [1]
    assert q.get_batch(5, 0.01) == []


def test_bad_caps_are_config_errors():
    with pytest.raises(ConfigError):
        FairQueue(per_source_cap=0)


def test_real_vehicles_keep_their_packets_while_one_source_floods_fake_headers():
    """Emulated vehicles and a flood of fake-header datagrams from one address share the
    queue; the engine drains a fixed number per round, far below what is offered."""
    from bridges.emulator import EmulatorConfig, Swarm
    from bridges.ingest import Ingest

    flood = b"\xfe" * 1472
    q: FairQueue[tuple[int, bytes, object]] = FairQueue(per_source_cap=128)
    ing = Ingest()
    for dg in Swarm(EmulatorConfig(robots=25, seed=21)).datagrams(2.0):
        q.put(("10.0.0.1", 14550), (dg.t_ns, dg.data, ("10.0.0.1", 14550)))
        for _ in range(50):
            q.put(("10.6.6.6", 666), (dg.t_ns, flood, ("10.6.6.6", 666)))
        for t_ns, data, peer in q.get_batch(8, 0.0):
            ing.feed(data, t_ns, "udpin:x", peer)
    for t_ns, data, peer in q.get_batch(100_000, 0.0):
        ing.feed(data, t_ns, "udpin:x", peer)
    rep = ing.stats(3 * 10**9)
    assert len(rep.vehicles) == 25
    assert sum(v.lost for v in rep.vehicles) == 0
    assert q.drops().get(("10.0.0.1", 14550), 0) == 0
    assert q.drops()[("10.6.6.6", 666)] > 0 and rep.cut_short > 0


def test_a_byte_bounded_source_holds_its_bytes_and_one_big_item_always_fits():
    q: FairQueue[bytes] = FairQueue(100, cost=len, quantum=1500, per_source_cost=10)
    assert [q.put("a", b"x" * 4) for _ in range(3)] == [True, True, False]
    assert q.put("b", b"y" * 50) is True  # larger than the bound, alone: taken
    assert q.depth_cost == 58 and q.drops() == {"a": 1}
    assert q.get_batch(10, 0.0) == [b"xxxx", b"xxxx", b"y" * 50]  # a quantum is 1,500 B
    assert q.depth_cost == 0
    assert [q.put("a", b"x" * 4) for _ in range(2)] == [True, True]  # its bytes came back


def test_drop_oldest_keeps_a_full_sources_newest_items_and_counts_the_rest():
    q: FairQueue[bytes] = FairQueue(
        100, cost=len, quantum=1500, per_source_cost=10, drop_oldest=True
    )
    for k in range(6):
        assert q.put("gateway", bytes([k]) * 4) is True
    assert q.drops() == {"gateway": 4} and q.depth == 2 and q.depth_cost == 8
    assert q.get_batch(10, 0.0) == [bytes([4]) * 4, bytes([5]) * 4]
