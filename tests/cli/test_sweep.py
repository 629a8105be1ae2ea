"""`dcl-gcs sweep` end to end on real Dask clusters (worker processes on loopback)."""

import socket

import numpy as np
import pytest

from cli.main import main
from dcl_gcs.methods import METHODS
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import run_batch
from experiments.plan import make_plan
from experiments.rows import ResultRow
from experiments.stats import series
from experiments.table import read_csv
from experiments.work import scenario_of


@pytest.mark.slow
def test_quick_sweep_writes_the_table_its_figure_plots(tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        main(["sweep", "noise", "--quick", "--workers", "2", "--out", str(out), "--no-progress"])
        == 0
    )
    assert "REPORT.md" in capsys.readouterr().out
    rows = read_csv(out / "results.csv", ResultRow)
    plan = make_plan("noise", list(METHODS), quick=True)
    points = plan.experiments[0].points
    # one row per point x method x seed, every registered method included
    assert len(rows) == len(points) * len(METHODS) * len(plan.seeds)
    assert {r.method for r in rows} == set(METHODS)
    assert sorted({r.x for r in rows}) == [p.noise_std_m for p in points]
    # the figure's medians come from the table, and the table holds the real trial results
    curves = series(rows, "noise")["R = 0.4"]
    top = points[-1]
    direct = run_batch(
        [scenario_of(top, s) for s in plan.seeds],
        "dcl-sparse",
        SolverConfig(iterations=plan.iterations, beta=top.beta),
    )
    assert curves["dcl-sparse"].at(top.x).median == float(np.median([r.ale for r in direct]))
    import matplotlib.image

    img = matplotlib.image.imread(out / "fig_noise.png")
    assert img.shape[0] > 300 and img.shape[1] > 300
    report = (out / "REPORT.md").read_text()
    assert "Robust to range noise" in report and "fig_noise.png" in report
    assert "| 0.300 |" in report  # the noise table lists the highest level


@pytest.mark.slow
def test_same_seeds_give_an_identical_table_on_any_cluster(tmp_path):
    from distributed import LocalCluster

    args = [
        "formation,sparsity",
        "--quick",
        "--methods",
        "baseline,dcl-sparse,dcl-mds",
        "--no-progress",
    ]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["sweep", *args, "--workers", "2", "--out", str(a)]) == 0
    with LocalCluster(
        n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        assert (
            main(["sweep", *args, "--scheduler", cluster.scheduler_address, "--out", str(b)]) == 0
        )
    for name in ("results.csv", "positions.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    rows = read_csv(a / "results.csv", ResultRow)
    assert {r.iteration for r in rows if r.experiment == "sparsity"} >= {0, 300}
    assert (a / "fig_formation.png").stat().st_size > 10_000


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sweep", "betta"], "unknown experiment 'betta'"),
        (["sweep", "noise", "--methods", "magic"], "unknown method"),
        (["sweep", "noise", "--seeds", "0"], "--seeds must be at least 1"),
        (["sweep", "noise", "--scheduler", "localhost"], "tcp://HOST:PORT"),
        (["sweep", "noise", "--scheduler", "tcp://127.0.0.1:99999"], "tcp://HOST:PORT"),
        (["sweep", "robots", "--max-robots", "4"], "--max-robots"),
    ],
)
def test_bad_input_is_one_clear_line(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and err.startswith("dcl-gcs sweep: error:")


@pytest.mark.slow
@pytest.mark.timeout(30)
def test_unreachable_scheduler_is_a_clear_error(capsys, tmp_path):
    address = f"tcp://127.0.0.1:{_closed_port()}"
    argv = ["sweep", "noise", "--quick", "--scheduler", address, "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1]
        == f"dcl-gcs sweep: error: cannot reach the Dask scheduler at {address} within 5 s (OSError)"
    )
    assert not (tmp_path / "results.csv").exists()
