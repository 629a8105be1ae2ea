import numpy as np
import pytest

from dcl_gcs.errors import ConfigError
from dcl_gcs.scenario import load_formation_csv, make_scenario, parse_emitter


def test_lattice_fills_the_side_and_boundary_uav_is_a_corner():
    sc = make_scenario("lattice", 25, side_m=3.0)
    assert sc.truth_m.min() == 0.0 and sc.truth_m.max() == 3.0
    assert tuple(sc.truth_m[sc.emitter]) in {(0.0, 0.0), (3.0, 0.0), (0.0, 3.0), (3.0, 3.0)}


def test_emitter_choices():
    assert make_scenario(emitter="none").emitter is None
    assert tuple(make_scenario(emitter="centre").truth_m[12]) == (0.5, 0.5)
    sc = make_scenario(emitter=(2.0, 2.0))
    assert sc.n_nodes == 26 and sc.emitter == 25
    with pytest.raises(ConfigError):
        make_scenario(emitter=99)
    assert parse_emitter("1.5,2") == (1.5, 2.0) and parse_emitter("7") == 7


def test_random_formation_is_fixed_by_seed():
    a, b, c = (make_scenario("random", 30, seed=s).truth_m for s in (1, 1, 2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_csv_formation(tmp_path):
    f = tmp_path / "f.csv"
    f.write_text("x,y\n0,0\n1,0\n0,1\n1,1\n")
    assert load_formation_csv(f).shape == (4, 2)
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,zero\n")
    with pytest.raises(ConfigError, match="not a CSV"):
        load_formation_csv(bad)
    for text in ("x\n1\n2\n3\n", "0,0\n1,0\n2\n3,3\n"):  # one column; a ragged row
        bad.write_text(text)
        with pytest.raises(ConfigError, match="each row is x,y"):
            load_formation_csv(bad)
    with pytest.raises(ConfigError, match="not found"):
        load_formation_csv(tmp_path / "missing.csv")


@pytest.mark.parametrize(
    "kw", [{"n_robots": 24}, {"radius_m": 0}, {"noise_std_m": -1}, {"side_m": float("nan")}]
)
def test_bad_scenarios_are_clear_errors(kw):
    with pytest.raises(ConfigError):
        make_scenario(**kw)
