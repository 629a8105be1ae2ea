"""Timelines: ticks inserted on an event stream's own clock; re-runs with other settings."""

from __future__ import annotations

from dcl_gcs.engine import EngineConfig, engine_config_to_dict
from dcl_gcs.events import Control, RangeReport, Tick
from dcl_gcs.timeline import with_overrides, with_ticks


def _report(t_ns: int) -> RangeReport:
    return RangeReport(t_ns, 1, 2, 0.5)


def test_a_tick_comes_before_the_first_event_at_or_after_it() -> None:
    out = list(with_ticks([_report(5), _report(10), _report(31)], 10, 10))
    assert [(type(e).__name__, e.t_ns) for e in out] == [
        ("RangeReport", 5),
        ("Tick", 10),
        ("RangeReport", 10),
        ("Tick", 20),
        ("Tick", 30),
        ("RangeReport", 31),
        ("Tick", 40),  # one more after the last event
    ]
    assert [e.t_ns for e in with_ticks([_report(5)], 10, 10, end_ns=30)][1:] == [10, 20, 30]


def test_overrides_change_each_start_and_the_ticks_iterations() -> None:
    start = Control(
        0, "start", {**engine_config_to_dict(EngineConfig()), "iterations_per_tick": 20}
    )
    events = [start, Tick(1, 20), Control(2, "reset", {})]
    assert list(with_overrides(events, {})) == events  # no overrides: the stream itself
    out = list(with_overrides(events, {"method": "baseline", "iterations_per_tick": 5}))
    assert out[0].config["method"] == "baseline" and out[0].config["iterations_per_tick"] == 5
    assert out[1] == Tick(1) and out[2] == events[2]  # the tick runs the session's count
