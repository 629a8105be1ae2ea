"""The live clock: ticks every period, and the inbox's turn after a tick that overran."""

from __future__ import annotations

import time

from dcl_gcs.app.engine_thread import INBOX_SOURCE_BYTES, LiveClock, new_inbox
from dcl_gcs.events import RawFrame, Tick


def test_after_a_tick_that_overran_the_inbox_is_drained_before_the_next_tick() -> None:
    """A tick longer than two periods: the queued datagrams come next, not the late tick
    (which is then counted late), so ranges keep landing while ticks cannot keep up."""
    clock = LiveClock(new_inbox(), tick_hz=2.0)
    seen: list[str] = []
    for ev in clock:
        if isinstance(ev, Tick):
            seen.append("tick")
            if seen.count("tick") == 1:
                for k in range(5):
                    clock.inbox.put(("udp", None), RawFrame(k, "udp", b"x" * 10))
                time.sleep(2.5 * clock.period_s)  # the tick's work, over its period
            else:
                break
        else:
            seen.append("frame")
    assert seen == ["tick", "frame", "frame", "frame", "frame", "frame", "tick"]
    assert clock.late_ticks >= 1 and clock.skipped_ticks >= 1


def test_the_inbox_keeps_a_flooding_senders_newest_bytes_and_counts_the_rest() -> None:
    inbox = new_inbox()
    size = 1000
    n = 3 * INBOX_SOURCE_BYTES // size
    for k in range(n):
        inbox.put(("udp", "gw"), RawFrame(k, "udp", b"\0" * size))
    inbox.put(("udp", "honest"), RawFrame(0, "udp", b"\1" * size))
    kept = inbox.depth
    assert inbox.depth_cost <= INBOX_SOURCE_BYTES + size
    assert inbox.drops() == {("udp", "gw"): n - (kept - 1)}
    got = inbox.get_batch(10**6, 0.0)
    gw = [f.t_ns for f in got if f.data[0] == 0]
    assert gw == list(range(n - len(gw), n))  # the newest, in order
