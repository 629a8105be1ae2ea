"""`dcl-gcs campaign`: it runs the dev-tooling campaign from a source checkout, and where the
campaign cannot be imported (a runtime install) it says so in one line."""

import subprocess
import sys
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import pytest

from cli import campaign as campaign_cmd
from cli.main import main

ROOT = Path(__file__).resolve().parents[2]
LINE = (
    "dcl-gcs campaign: error: campaign is dev tooling: run it from a source checkout with "
    "the dev extras: make setup"
)


def test_a_runtime_install_holds_the_experiments_but_not_the_campaign():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    include = pyproject["tool"]["setuptools"]["packages"]["find"]["include"]
    tops = [d.name for d in ROOT.iterdir() if (d / "__init__.py").is_file()]
    installed = {t for t in tops if any(fnmatch(t, pattern) for pattern in include)}
    assert {"dcl_gcs", "cli", "experiments"} <= installed  # `dcl-gcs sweep` is a runtime command
    assert {"campaign", "tests"} <= set(tops) - installed


def test_without_the_campaign_the_command_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "campaign", None)  # import campaign: ModuleNotFoundError
    monkeypatch.setitem(sys.modules, "campaign.cli", None)
    monkeypatch.setattr(campaign_cmd, "source_checkout", lambda: None)
    assert main(["campaign", "--only", "fuzz"]) == 2
    assert capsys.readouterr().err.strip() == LINE


def test_without_the_dev_extras_the_command_names_them(monkeypatch, capsys):
    monkeypatch.setattr("campaign.cli.DEV_EXTRAS", ("hypothesis", "no_such_dev_tool"))
    assert main(["campaign", "--only", "fuzz"]) == 2
    assert capsys.readouterr().err.strip() == f"{LINE} (missing: no_such_dev_tool)"


def test_the_campaign_runs_from_the_source_checkout_outside_it(tmp_path):
    """From another directory `campaign` is not on sys.path: the command finds the checkout."""
    cmd = [sys.executable, "-m", "cli.main", "campaign", "--only", "nope"]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().startswith("dcl-gcs campaign: error: unknown case(s) nope; cases: soak")


@pytest.mark.parametrize("argv", [["--only", "nope"], ["--help"]])
def test_python_m_campaign_is_the_same_command(argv):
    r = subprocess.run(
        [sys.executable, "-m", "campaign", *argv], cwd=ROOT, capture_output=True, text=True
    )
    if argv == ["--help"]:
        assert r.returncode == 0 and "usage: dcl-gcs campaign" in r.stdout
    else:
        assert r.returncode == 2 and "unknown case(s) nope" in r.stderr
