import numpy as np

from dcl_gcs.graph import s1_edges
from dcl_gcs.scenario import make_scenario
from dcl_gcs.theorem import beta_bounds
from dcl_gcs.trials import measured_graph


def test_beta_bounds_per_s1_edge():
    sc = make_scenario(radius_m=0.4, emitter="none")
    s1 = s1_edges(measured_graph(sc))
    b = beta_bounds(sc.truth_m, s1)
    assert b.lower.shape == b.upper.shape == (s1.n_edges,)
    assert np.all(b.upper > 0) and np.all(b.lower > 0)
    # with noise-free angles eta_ik is exactly eta_kj + eta_ij - 2(sqrt(..) cos_hat - d d cos)
    assert np.isfinite(b.median_lower) and np.isfinite(b.median_upper)
    lo, hi = b.feasible
    assert lo == b.lower.max() and hi == b.upper.min()
