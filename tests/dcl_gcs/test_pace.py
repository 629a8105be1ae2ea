"""RealTime pacing steered from another thread: pause holds ticks back, seek runs fast to a
time, a rewinding seek lets ticks through until the source restarted, close ends a wait."""

from __future__ import annotations

import threading

from dcl_gcs.pace import RealTime

S = 1_000_000_000


def run_ticks(pace: RealTime, times_ns: list[int], passed: list[int]) -> threading.Thread:
    def go() -> None:
        for t in times_ns:
            pace.wait(t)
            passed.append(t)

    th = threading.Thread(target=go, daemon=True)
    th.start()
    return th


def test_paused_pace_lets_no_tick_through_until_play() -> None:
    pace = RealTime(1000.0)
    pace.pause()
    passed: list[int] = []
    th = run_ticks(pace, [0, S, 2 * S], passed)
    th.join(0.3)
    assert passed == []
    pace.play()
    th.join(5)
    assert passed == [0, S, 2 * S]


def test_seek_forward_runs_fast_to_the_time_then_paces() -> None:
    pace = RealTime(1.0)  # real time: 100 ticks of 1 s would take 100 s
    pace.seek(50 * S)
    passed: list[int] = []
    th = run_ticks(pace, [k * S for k in range(100)], passed)
    th.join(5)
    # the ticks before 50 s passed at once; the one at 50 s is due at once (the new
    # origin), the next one a second later
    assert passed[:51] == [k * S for k in range(51)]
    assert not pace.seeking
    pace.close()
    th.join(5)
    assert not th.is_alive()


def test_rewinding_seek_lets_ticks_through_until_rewound() -> None:
    pace = RealTime(1.0)
    pace.wait(10 * S)
    pace.seek(3 * S, rewind=True)
    pace.wait(11 * S)  # the old source's next ticks pass at once
    pace.wait(12 * S)
    pace.rewound()
    for k in range(3):
        pace.wait(k * S)  # the restarted source, fast up to 3 s
    assert pace.seeking
    pace.wait(3 * S)
    assert not pace.seeking and pace.position_ns == 3 * S


def test_idle_runs_while_paused_and_close_ends_the_wait() -> None:
    calls: list[int] = []
    pace = RealTime(1.0, idle=lambda: calls.append(1))
    pace.pause()
    passed: list[int] = []
    th = run_ticks(pace, [0], passed)
    th.join(0.3)
    assert calls, "idle did not run while paused"
    pace.close()
    th.join(5)
    assert not th.is_alive()


def test_the_pace_reports_how_long_it_waited() -> None:
    """Tick timings leave the pacing out (a paused replay is not a slow tick)."""
    pace = RealTime(1.0)
    pace.wait(0)
    pace.wait(S // 5)  # due 0.2 s after the first
    assert 0.1 < pace.last_wait_s < 5.0
