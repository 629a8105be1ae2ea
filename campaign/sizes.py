"""How big each campaign case runs: the CI default, `--long` (the issue's sizes), and tiny
(the test that proves every case still runs)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sizes:
    """soak_s: load soak length; soak_robots: UGVs beside the UAV; ws_clients: clients per
    churn round; ws_rounds: churn rounds; fuzz_datagrams: mutated and random datagrams;
    hypothesis_examples: hypothesis-drawn datagrams (part of fuzz); api_examples:
    schemathesis examples per operation and mode; fault_s: length of a synthetic fault run;
    flood_frames: forged frames of the signing flood; judge_timing: whether checks on
    timing (tick lateness, a reader's longest wait, ticks in a fixed wall time) decide a
    case; off for TINY, whose test must hold on a loaded CI machine (the figures are still
    measured and kept).

    The attack cases (campaign.attacks, campaign.attacks_edge): overrun_robots and
    health_requests: the overrunning-tick attack; attack_s: length of each flood or
    downlink attack; junk_sources: one-byte junk peers beside the downlink;
    slow_reader_robots, slow_reader_s: vehicles a never-reading TCP client carries, and for how long; junk_mbit and
    flood_mbit: paced rates of the junk and fake-header floods; tcpin_frames: frames of the
    two splitting tcpin clients; bomb_readers: CLI readers each MCAP bomb goes through."""

    long: bool = False
    soak_s: float = 60.0
    soak_robots: int = 200
    ws_clients: int = 100
    ws_rounds: int = 5
    fuzz_datagrams: int = 20_000
    hypothesis_examples: int = 1_000
    api_examples: int = 8
    fault_s: float = 20.0
    flood_frames: int = 20_000
    kill_after_s: float = 3.5
    judge_timing: bool = True
    overrun_robots: int = 100
    health_requests: int = 100
    attack_s: float = 10.0
    junk_sources: int = 3000
    slow_reader_robots: int = 200
    slow_reader_s: float = 15.0
    junk_mbit: float = 80.0
    flood_mbit: float = 100.0
    tcpin_frames: int = 1000
    bomb_readers: tuple[str, ...] = ("logs info", "logs recover", "replay", "analyze")


CI = Sizes()
LONG = Sizes(
    long=True,
    soak_s=600.0,
    ws_rounds=30,
    fuzz_datagrams=120_000,
    hypothesis_examples=5_000,
    api_examples=40,
    fault_s=60.0,
    flood_frames=100_000,
)
TINY = Sizes(
    soak_s=4.0,
    soak_robots=30,
    ws_clients=10,
    ws_rounds=1,
    fuzz_datagrams=500,
    hypothesis_examples=50,
    api_examples=1,
    fault_s=20.0,
    flood_frames=500,
    kill_after_s=2.5,
    judge_timing=False,
    health_requests=20,
    attack_s=4.0,
    junk_sources=500,
    slow_reader_s=4.0,
    tcpin_frames=400,
    bomb_readers=("logs info",),
)
