from __future__ import annotations

import numpy as np
import pytest

from dcl_gcs.events import Estimate, RangeReport, TruthSample
from logs.analysis import AnalysisOptions, analyze_file
from logs.errors import LogError
from logs.recorder import Recorder
from logs.report import write_report

TRUTH = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]])


def _session(path, final_m: np.ndarray, rotate: float = 0.7) -> None:
    """Truth, ranges, and 10 estimates moving from noise to `final_m`, rotated and shifted."""
    rng = np.random.default_rng(1)
    c, s_ = np.cos(rotate), np.sin(rotate)
    rot = np.array([[c, -s_], [s_, c]])
    with Recorder(path, {"config": {"method": "emitter"}}) as rec:
        for rid, (x, y) in enumerate(TRUTH, start=1):
            rec.event(TruthSample(0, rid, float(x), float(y)))
        for i in range(5):
            for j in range(i + 1, 5):
                d = float(np.linalg.norm(TRUTH[i] - TRUTH[j]))
                rec.event(RangeReport(1, i + 1, j + 1, d, 0.05))
        start = rng.uniform(size=(5, 2))
        for k in range(10):
            w = min(1.0, k / 5)
            pos = ((1 - w) * start + w * final_m) @ rot.T + 3.0
            rec.estimate(
                Estimate(10**9 * (k + 1), k + 1, "emitter", (1, 2, 3, 4, 5), pos, 20 * k, 0.0, 10)
            )
        rec.stats(11 * 10**9, {"links": {"udp:1": {"packets": 100, "lost": 3}}})


def test_rigid_motion_of_the_truth_is_zero_error_and_converges(tmp_path):
    p = tmp_path / "s.mcap"
    _session(p, TRUTH)
    (run,) = analyze_file(p, AnalysisOptions(progress=False)).runs
    assert run.final_ale == pytest.approx(0.0, abs=1e-9)
    assert run.final_rmse_m == pytest.approx(0.0, abs=1e-9)
    assert run.converge_s == pytest.approx(6.0)  # estimate k=5 at t=6 s from the first message
    assert run.flipped == ()
    assert run.crlb_rmse_m is not None and 0 < run.crlb_rmse_m < 0.1


def test_a_folded_robot_is_flipped(tmp_path):
    p = tmp_path / "s.mcap"
    folded = TRUTH.copy()
    folded[4] = [0.5, 1.5]  # the centre robot mirrored over the top edge
    _session(p, folded)
    fa = analyze_file(p, AnalysisOptions(progress=False))
    (run,) = fa.runs
    assert 5 in run.flipped and run.per_robot_error_m[5] > 0.5
    assert run.converge_s is None
    assert fa.link_stats["links.udp:1.lost"] == 3.0


def test_report_and_plots(tmp_path):
    p = tmp_path / "s.mcap"
    _session(p, TRUTH)
    files = [analyze_file(p, AnalysisOptions(progress=False))]
    written = write_report(files, AnalysisOptions(), tmp_path / "out")
    names = {w.name for w in written}
    assert names == {
        "report.md",
        "figures.json",
        "ale_over_time.png",
        "rmse_over_time.png",
        "per_robot_error.png",
    }
    assert all(w.stat().st_size > 0 for w in written)
    md = (tmp_path / "out" / "report.md").read_text()
    assert "| s.mcap | emitter | 10 |" in md and "links.udp:1.lost" in md


def test_no_truth_is_a_note_not_a_crash(tmp_path):
    p = tmp_path / "s.mcap"
    with Recorder(p, {}) as rec:
        rec.tick(1, 20)
    fa = analyze_file(p, AnalysisOptions(progress=False))
    assert fa.runs == [] and any("no ground truth" in n for n in fa.notes)


def test_bad_thresholds_are_clear_errors():
    with pytest.raises(LogError):
        AnalysisOptions(flip_error_m=0)
    with pytest.raises(LogError):
        AnalysisOptions(converge_pair_error_m=float("nan"))
