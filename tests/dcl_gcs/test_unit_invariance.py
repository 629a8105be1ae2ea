"""Every method is invariant to the unit of length: scale every length by 8 (exact in
binary floating point) and every estimate scales by 8, bit for bit."""

import numpy as np
import pytest

from dcl_gcs.methods import METHODS
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import run_batch


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_is_invariant_to_the_unit_of_length(method):
    cfg = SolverConfig(iterations=600)
    seeds = range(3)
    small = [make_scenario("lattice", 25, 1.0, 0.4, 0.05, seed=s) for s in seeds]
    big = [make_scenario("lattice", 25, 8.0, 3.2, 0.4, seed=s) for s in seeds]
    for a, b in zip(run_batch(small, method, cfg), run_batch(big, method, cfg), strict=True):
        assert np.array_equal(b.estimate_m, 8.0 * a.estimate_m)


def test_the_legacy_floor_of_old_recordings_is_kept():
    old = SolverConfig.from_dict({"alpha": 0.5, "beta": 0.5, "iterations": 20})
    assert old.unit_invariant is False and SolverConfig().unit_invariant is True
