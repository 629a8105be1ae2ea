"""REPORT.md's verdicts follow the numbers of the results table."""

from experiments.report import build_claims
from experiments.rows import ResultRow
from experiments.stats import series


def _row(experiment, x_name, x, method, seed, ale):
    return ResultRow(
        experiment=experiment,
        panel="p",
        x_name=x_name,
        x=float(x),
        method=method,
        seed=seed,
        iteration=10,
        formation="lattice",
        robots=25,
        side_m=1.0,
        radius_m=0.4,
        noise_std_m=0.0,
        uav_node=0,
        uav_distance_m=0.7,
        alpha=0.5,
        beta=0.5,
        iterations=10,
        ale=float(ale),
        rmse_m=0.0,
        diverged=False,
    )


def _rows(experiment, x_name, xs, ale_of):
    return [
        _row(experiment, x_name, x, m, s, ale_of(m, x) + s)
        for x in xs
        for m in ("baseline", "emitter", "s1", "dcl-sparse")
        for s in range(3)
    ]


def test_report_verdicts_follow_the_numbers():
    methods = ["baseline", "emitter", "s1", "dcl-sparse"]
    good = _rows(
        "noise",
        "noise_std_m",
        [0, 0.1, 0.3],
        lambda m, x: 1 + x if m == "dcl-sparse" else 100 + 300 * x,
    )
    bad = _rows(
        "noise", "noise_std_m", [0, 0.1, 0.3], lambda m, x: 500 if m == "dcl-sparse" else 100
    )
    noise_good = next(c for c in build_claims(good, [], methods) if "noise" in c.title)
    noise_bad = next(c for c in build_claims(bad, [], methods) if "noise" in c.title)
    assert noise_good.verdict == "supported" and noise_bad.verdict == "not supported"
    assert "2.0" in noise_good.summary  # dcl-sparse median at noise 0 (1 + seed 1)
    missing = next(c for c in build_claims(good, [], methods) if "robots" in c.title)
    assert missing.verdict == "not evaluated"
    assert series(good, "noise")["p"]["dcl-sparse"].median.tolist() == [2.0, 2.1, 2.3]
