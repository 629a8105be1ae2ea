"""The synthetic swarm as a source of session events (see `driver.drive`): the emulator's
real MAVLink datagrams as `RawFrame`s, ticked (`dcl_gcs.timeline.with_ticks`)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from bridges.emulator import Swarm
from dcl_gcs.events import RawFrame
from dcl_gcs.timeline import with_ticks

LINK = "udpin:127.0.0.1:14550"
T0_NS = 1_700_000_000_000_000_000


def synthetic_events(
    swarm: Swarm,
    duration_s: float,
    t0_ns: int = T0_NS,
    tick_hz: float = 10.0,
    link: str = LINK,
    first_tick_ns: int | None = None,
) -> Iterator[Any]:
    """The swarm's datagrams from t0_ns as RawFrames on `link`, a Tick every 1/tick_hz
    (the first one period after t0_ns unless first_tick_ns says otherwise)."""
    period_ns = int(1e9 / tick_hz)
    frames = (RawFrame(dg.t_ns, link, dg.data) for dg in swarm.datagrams(duration_s, t0_ns=t0_ns))
    first = t0_ns + period_ns if first_tick_ns is None else first_tick_ns
    return with_ticks(frames, period_ns, first)
