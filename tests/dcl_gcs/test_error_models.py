import numpy as np
import pytest

from dcl_gcs.error_models import (
    Empirical,
    Gaussian,
    Uwb,
    UwbParams,
    error_statistics,
    make_error_model,
)
from dcl_gcs.errors import ConfigError
from dcl_gcs.graph import measure
from dcl_gcs.scenario import make_scenario


def _uwb_sample(n: int = 200_000, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    d = rng.uniform(1.0, 9.0, n)  # the published data: 1-9 m
    return d, Uwb().draw(d, rng)


def test_uwb_matches_the_published_figures():
    d, e = _uwb_sample()
    dropped = np.isnan(e)
    assert not dropped.any()  # a held link keeps its latest report
    reports = Uwb().report_noise(d, np.random.default_rng(1))
    assert 0.015 < np.isnan(reports).mean() < 0.025  # a stream of reports loses some
    s = error_statistics(e)
    assert s["median_m"] == pytest.approx(0.01, abs=0.01)
    assert s["robust_sigma_m"] == pytest.approx(0.15, abs=0.015)
    assert s["std_m"] == pytest.approx(0.24, abs=0.02)
    assert s["p95_m"] == pytest.approx(0.39, abs=0.03)
    assert s["p99_m"] == pytest.approx(0.73, abs=0.06)
    assert s["beyond_0_3"] == pytest.approx(0.08, abs=0.01)
    assert s["beyond_1"] == pytest.approx(0.005, abs=0.0015)
    ok = ~dropped
    near = np.mean(e[ok & (d < 2.0)] > 0.3)
    far = np.mean(e[ok & (d > 6.0)] > 0.3)
    assert near == pytest.approx(0.20, abs=0.02)
    assert far == pytest.approx(0.01, abs=0.004)


def test_uwb_bias_persists_per_link():
    rng = np.random.default_rng(3)
    d = rng.uniform(1.0, 9.0, 20_000)
    model = Uwb()
    bias = model.link_bias(d, rng)
    a = bias + model.report_noise(d, rng)
    b = bias + model.report_noise(d, rng)
    ok = np.isfinite(a) & np.isfinite(b) & (np.abs(a - b) < 1.0)
    assert np.corrcoef(a[ok], b[ok])[0, 1] > 0.6  # not independent from report to report


def test_gaussian_model_is_todays_noise():
    rng = np.random.default_rng(0)
    e = Gaussian(0.1).draw(np.ones(100_000), rng)
    assert np.std(e) == pytest.approx(0.1, rel=0.02) and abs(np.mean(e)) < 0.002


def test_empirical_resamples_by_distance():
    rng = np.random.default_rng(1)
    t = rng.uniform(0.5, 10.0, 4000)
    err = np.where(t < 5.0, 0.5, -0.2) + 0.01 * rng.standard_normal(t.size)
    model = Empirical(t, err)
    near = model.draw(np.full(2000, 2.0), rng)
    far = model.draw(np.full(2000, 8.0), rng)
    assert np.all(np.abs(near - 0.5) < 0.1) and np.all(np.abs(far + 0.2) < 0.1)
    assert set(np.round(near, 12)) <= set(np.round(err, 12))  # only the user's own errors
    with pytest.raises(ConfigError):
        Empirical(t[:5], err[:5])
    with pytest.raises(ConfigError):
        make_error_model("laser")


def test_measure_with_a_model_drops_and_biases_ranges():
    base = make_scenario("random", 25, side_m=20.0, radius_m=8.0, seed=2, emitter="none")
    plain = measure(base, with_emitter=False)
    sc = make_scenario(
        "random",
        25,
        side_m=20.0,
        radius_m=8.0,
        seed=2,
        emitter="none",
        errors=Uwb(UwbParams(link_loss_p=0.1)),
    )
    g = measure(sc, with_emitter=False)
    assert g.n_edges < plain.n_edges and sc.describe()["errors"] == "uwb"
    true_d = np.linalg.norm(sc.truth_m[g.edge_i] - sc.truth_m[g.edge_j], axis=1)
    assert np.median(g.range_m - true_d) > -0.05
    again = measure(sc, with_emitter=False)
    assert np.array_equal(g.range_m, again.range_m)  # seeded
