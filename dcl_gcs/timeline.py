"""Timelines of session events: ticks inserted into timed events, and a recorded stream
re-run with other engine settings. Pure transforms of iterables (see `dcl_gcs.app.driver`).

- `with_ticks`: timed events with a `Tick` inserted every period of their own timeline;
- `with_overrides`: a recorded stream with engine settings replaced (a re-run).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from dcl_gcs.engine import engine_config_from_dict, engine_config_to_dict
from dcl_gcs.events import Control, Tick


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
