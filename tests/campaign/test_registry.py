"""Cases are found where they are written: adding one is a one-file change."""

import sys
import textwrap

import pytest

import campaign
from campaign import run_campaign
from campaign.registry import GROUPS, Case, case, cases
from campaign.sizes import TINY
from dcl_gcs.errors import ConfigError


def test_every_case_is_found_in_group_order():
    found = cases()
    assert list(found)[:2] == ["soak", "ws_churn"]
    assert {"sigkill", "disk_full", "fuzz", "api_schema", "bad_files", "signing_flood"} <= set(
        found
    )
    groups = [c.group for c in found.values()]
    assert groups == sorted(groups, key=GROUPS.index)
    assert all(isinstance(c, Case) and c.name == n for n, c in found.items())


def test_a_case_in_a_new_module_runs_with_nothing_else_changed(tmp_path, monkeypatch):
    (tmp_path / "zz_extra_cases.py").write_text(
        textwrap.dedent(
            """
            from campaign.registry import case
            from campaign.report import Row, row
            from campaign.sizes import Sizes


            @case("faults")
            def extra_case(sizes: Sizes) -> Row:
                return row("extra_case", "faults", "did it", "1", "nothing", [], {"n": 1}, sizes.long)
            """
        )
    )
    monkeypatch.setattr(campaign, "__path__", [*campaign.__path__, str(tmp_path)])
    monkeypatch.delitem(sys.modules, "campaign.zz_extra_cases", raising=False)
    try:
        found = cases()
        assert found["extra_case"].group == "faults"
        assert list(found).index("extra_case") < list(found).index(
            "fuzz"
        )  # faults before bad_input
        (r,) = run_campaign(TINY, ["extra_case"])
        assert (
            r.ok and r.figures == {"n": 1} and r.command == "python -m campaign --only extra_case"
        )
    finally:
        sys.modules.pop("campaign.zz_extra_cases", None)


def test_an_unknown_group_is_refused():
    with pytest.raises(ConfigError, match="unknown campaign group 'weather'"):
        case("weather")
