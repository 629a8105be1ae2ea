"""Sources of session events that need no network or wall clock (see `driver.drive`).

- `with_ticks`: timed events with a `Tick` inserted every period of their own timeline;
- `synthetic_events`: the emulator's real MAVLink datagrams as `RawFrame`s, ticked;
- `with_overrides`: a recorded stream with engine settings replaced (a re-run).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from bridges.emulator import Swarm
from dcl_gcs.engine import engine_config_from_dict, engine_config_to_dict
from dcl_gcs.events import Control, RawFrame, Tick

LINK = "udpin:127.0.0.1:14550"
T0_NS = 1_700_000_000_000_000_000


def with_ticks(
    events: Iterable[Any], period_ns: int, first_tick_ns: int, end_ns: int | None = None
) -> Iterator[Any]:
    """`events` (each with a `t_ns`, in time order) with Tick(t) at first_tick_ns and every
    period_ns after, each before the first event at or after it; after the last event, one
    more tick, or (end_ns given) every tick up to end_ns."""
    next_tick = first_tick_ns
    for ev in events:
        while ev.t_ns >= next_tick:
            yield Tick(next_tick)
            next_tick += period_ns
        yield ev
    if end_ns is None:
        yield Tick(next_tick)
        return
    while next_tick <= end_ns:
        yield Tick(next_tick)
        next_tick += period_ns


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


def with_overrides(events: Iterable[Any], overrides: Mapping[str, Any]) -> Iterator[Any]:
    """A recorded stream re-run with other engine settings: every Control's config gets
    `overrides` (method, alpha, beta, radius_m, edge_ttl_s, seed, iterations_per_tick), and
    with iterations_per_tick overridden the ticks run the session's count."""
    return _overridden(events, overrides) if overrides else iter(events)


def _overridden(events: Iterable[Any], overrides: Mapping[str, Any]) -> Iterator[Any]:
    ipt = overrides.get("iterations_per_tick")
    for ev in events:
        if isinstance(ev, Control) and ev.action != "reset":
            cfg = engine_config_from_dict(ev.config).changed(overrides)
            config = {**ev.config, **engine_config_to_dict(cfg)}
            if ipt is not None:
                config["iterations_per_tick"] = ipt
            yield Control(ev.t_ns, ev.action, config)
        elif isinstance(ev, Tick) and ipt is not None:
            yield Tick(ev.t_ns)
        else:
            yield ev
