"""The committed golden session: its analysis figures, and a bit-exact replay of it."""

from __future__ import annotations

import json
import math

import pytest

from dcl_gcs.engine import Localizer
from dcl_gcs.events import RangeReport, VehicleSeen
from logs.analysis import AnalysisOptions, analyze
from logs.info import summarize
from logs.replay_source import Control, RecordedEstimate, Tick, iter_session_events
from logs.report import figures
from tests.logs.make_golden import EXPECTED, GOLDEN, engine_config_from


def _close(got, want, path="") -> None:
    if isinstance(want, dict):
        assert set(got) == set(want), path
        for k in want:
            _close(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), path
        for k, (g, w) in enumerate(zip(got, want, strict=True)):
            _close(g, w, f"{path}[{k}]")
    elif isinstance(want, float):
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12), f"{path}: {got} != {want}"
    else:
        assert got == want, path


def test_golden_file_is_small_and_complete():
    assert GOLDEN.stat().st_size < 300_000
    sm = summarize(GOLDEN)
    assert sm.complete and sm.has_truth and len(sm.robots) == 16 and sm.uavs == (1,)
    assert sm.methods == ("dcl-sparse", "baseline") and sm.ticks == 60


def test_analysis_reproduces_the_expected_figures():
    want = json.loads(EXPECTED.read_text())
    got = json.loads(json.dumps(figures(analyze([GOLDEN], AnalysisOptions(progress=False)))))
    _close(got, want)
    runs = want["files"][0]["runs"]
    assert [r["method"] for r in runs] == ["dcl-sparse", "baseline"]
    sparse = runs[0]
    assert (
        sparse["final_rmse_m"] < 0.02
        and sparse["converge_s"] is not None
        and sparse["flipped"] == []
    )
    assert 0 < sparse["crlb_rmse_m"] < 0.05


def test_replaying_the_golden_session_gives_identical_estimates():
    loc: Localizer | None = None
    compared = 0
    pending = None
    for ev in iter_session_events(GOLDEN, include_events=True):
        if isinstance(ev, Control):
            cfg = engine_config_from(ev.config)
            if loc is None:
                loc = Localizer(cfg)
            else:
                loc.reconfigure(cfg)
        elif isinstance(ev, VehicleSeen):
            assert loc is not None
            loc.add_robot(ev.robot_id, ev.is_uav)
        elif isinstance(ev, RangeReport):
            assert loc is not None
            loc.add_range(ev)
        elif isinstance(ev, Tick):
            assert loc is not None
            assert ev.iterations is not None  # the golden file records each tick's iterations
            pending = loc.step(ev.iterations, ev.t_ns)
        elif isinstance(ev, RecordedEstimate):
            assert pending is not None and ev.differences(pending) == []
            compared += 1
    assert compared == 60


@pytest.mark.parametrize("flip", [0.0001, 1.0])
def test_flip_threshold_counts_robots(flip):
    (f,) = analyze([GOLDEN], AnalysisOptions(flip_error_m=flip, progress=False))
    sparse = f.runs[0]
    if flip < 0.001:
        assert len(sparse.flipped) >= 10
    else:
        assert sparse.flipped == ()
