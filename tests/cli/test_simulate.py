import json

import pytest

from cli.main import main


def test_json_contract(capsys):
    assert main(["simulate", "--seeds", "0-1", "--iterations", "200", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario"]["robots"] == 25 and doc["scenario"]["radius_m"] == 0.4
    runs = doc["runs"]
    assert {r["method"] for r in runs} >= {"baseline", "emitter", "s1", "dcl-sparse"}
    for r in runs:
        assert set(r) >= {"method", "seed", "ale", "rmse_m", "iterations", "truth", "estimate"}
        assert len(r["truth"]) == len(r["estimate"]) == 25 and len(r["truth"][0]) == 2
        assert isinstance(r["ale"], float) and r["iterations"] == 200
    assert {r["seed"] for r in runs} == {0, 1}


def test_table_and_plot(capsys, tmp_path):
    out = tmp_path / "f.png"
    assert (
        main(
            [
                "simulate",
                "--seeds",
                "0",
                "--iterations",
                "100",
                "--methods",
                "baseline,dcl-sparse",
                "--plot",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "dcl-sparse" in text and "median ALE" in text
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--methods", "magic"],
        ["simulate", "--seeds", "9-1"],
        ["simulate", "--robots", "7"],
        ["simulate", "--alpha", "3"],
        ["simulate", "--formation", "/no/such.csv"],
    ],
)
def test_bad_input_is_one_clear_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dcl-gcs simulate: error:")


def test_status_per_robot_and_warning_on_a_split_graph(capsys):
    argv = ["simulate", "--seeds", "0", "--iterations", "50", "--methods", "central"]
    assert main([*argv, "--radius", "0.2", "--uav", "none", "--json"]) == 0
    cap = capsys.readouterr()
    run = json.loads(cap.out)["runs"][0]
    assert len(run["status"]) == 25 and "localized" not in run["status"]
    assert "warning: central: 1 of 1 runs have robots not localized" in cap.err
    assert main([*argv, "--radius", "0.4", "--json"]) == 0
    cap = capsys.readouterr()
    run = json.loads(cap.out)["runs"][0]
    assert run["status"] == ["localized"] * 25 and "warning" not in cap.err
    assert len(run["std_m"]) == 25 and all(s is not None and s >= 0 for s in run["std_m"])


def test_beyond_the_std_cap_statuses_stay_and_stds_are_null(capsys, monkeypatch):
    """A swarm larger than trials.STD_MAX_ROBOTS (a dense pseudo-inverse) gets its statuses
    but no std, and no robot is called `uncertain` for want of one."""
    monkeypatch.setattr("dcl_gcs.trials.STD_MAX_ROBOTS", 24)
    argv = ["simulate", "--seeds", "0", "--iterations", "50", "--methods", "central", "--json"]
    assert main([*argv, "--radius", "0.4"]) == 0
    run = json.loads(capsys.readouterr().out)["runs"][0]
    assert run["status"] == ["localized"] * 25 and run["std_m"] == [None] * 25


def test_error_models_from_the_command_line(capsys, tmp_path):
    argv = ["simulate", "--seeds", "0", "--methods", "central", "--formation", "random"]
    argv += ["--side", "20", "--radius", "8", "--json"]
    assert main([*argv, "--errors", "uwb"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["errors"] == "uwb"
    cal = tmp_path / "cal.csv"
    rows = [f"{1 + k * 0.01:.2f},{0.05 * ((k % 7) - 3):.3f}" for k in range(600)]
    cal.write_text("true_m,err_m\n" + "\n".join(rows) + "\n")
    assert main([*argv, "--errors", f"empirical:{cal}"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"]["errors"] == "empirical"
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    assert main([*argv, "--errors", f"empirical:{bad}"]) == 2
    assert "true_m and err_m" in capsys.readouterr().err
    assert main([*argv, "--errors", "laser"]) == 2
