"""Estimates a user can trust on UWB ranging (issue 12), measured here.

Scenario: 25 random robots in a 20 m square, R = 8 m, the UAV at the boundary node, one
range per pair, `--seeds` seeds (default 50), each method from the seed's random start.
Errors: `uwb` (dcl_gcs.error_models) and Gaussian with std 0.15 m (the UWB robust sigma).

Reference: a robust (soft-L1, scale 0.15 m) least-squares fit of the measured ranges
started at the truth (scipy `least_squares`), the best a user could get without the
folds a random start can fall into.

Figures, per error model and method:
- aligned RMSE: median over seeds, and p90, as ratios to the reference's; the p90 is
  counted over robots flagged `localized` only (aligned on them);
- Gaussian: the robust default against the plain loss ("today"), and against the CRLB;
- flags: of the robots more than 3 sigma (0.45 m) off, the fraction flagged not
  `localized` (ambiguous by the flip tests, or `uncertain`: 2-sigma radius beyond 0.45 m)
  (recall); of the robots flagged, the fraction within 1 sigma (false alarms);
- ellipses: the fraction of localized robots whose error lies inside their 2-sigma
  (95.45%) ellipse.

Targets (issue 12; the best of central and dcl-mds): uwb median <= 1.1x, p90 <= 1.5x;
Gaussian within 2% of the plain loss; recall >= 90%, false alarms <= 30%; ellipses hold
90-98% (Gaussian) and >= 85% (uwb). Every target is printed PASS or FAIL; exit 1 if any fails.

    .venv/bin/python benchmarks/bench_robust.py [--seeds 50] [--first-seed 0] [--methods ...]

A change to the flags or the uncertainty is chosen on `--first-seed 50` (seeds 50-99), and
only then reported on seeds 0-49, so that no cut is tuned to the seeds the figures quote.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from dcl_gcs.error_models import ErrorModel, Uwb
from dcl_gcs.localizability import (
    LOCALIZED,
    TOLERANCE_SIGMAS,
    UNCERTAIN,
    assess_problem,
    mark_uncertain,
)
from dcl_gcs.methods import get_method
from dcl_gcs.metrics import align_rigid, crlb_rmse
from dcl_gcs.scenario import Scenario, make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import initial_estimates, measured_graph, scenario_problem
from dcl_gcs.uncertainty import coverage, range_sigma, std_from_cov, trusted_covariances

SIGMA_M = 0.15


@dataclass
class Tally:
    rmse: list[float]
    rmse_localized: list[float]
    errors: list[np.ndarray]
    flagged: list[np.ndarray]
    inside: list[np.ndarray]
    statuses: list[tuple[str, ...]]


def reference_fit(sc: Scenario) -> np.ndarray:
    """(n, 2) soft-L1 fit of the measured ranges started at the truth."""
    g = measured_graph(sc)

    def residual(v: np.ndarray) -> np.ndarray:
        x = v.reshape(-1, 2)
        return np.linalg.norm(x[g.edge_j] - x[g.edge_i], axis=1) - g.range_m

    r = least_squares(residual, sc.truth_m.ravel(), loss="soft_l1", f_scale=SIGMA_M)
    return np.asarray(r.x).reshape(-1, 2)


def rmse(truth: np.ndarray, est: np.ndarray, on: np.ndarray | None = None) -> float:
    """Aligned RMSE; with `on` (n,) bool, aligned on those robots and over them only."""
    sel = np.ones(truth.shape[0], dtype=bool) if on is None else on
    if sel.sum() < 3:
        return float("nan")
    err = align_rigid(truth[sel], est[sel]) - truth[sel]
    return float(np.sqrt(np.mean(np.sum(err * err, axis=1))))


def errors_aligned_on(truth: np.ndarray, est: np.ndarray, on: np.ndarray) -> np.ndarray:
    """(n,) every robot's error after the rigid alignment fitted on the robots `on`."""
    sel = on if on.sum() >= 3 else np.ones(truth.shape[0], dtype=bool)
    mt, me = truth[sel].mean(axis=0), est[sel].mean(axis=0)
    u, _, vt = np.linalg.svd((est[sel] - me).T @ (truth[sel] - mt))
    aligned = (est - me) @ (u @ vt) + mt
    return np.asarray(np.linalg.norm(aligned - truth, axis=1))


def run(
    method_name: str, scenarios: list[Scenario], cfg: SolverConfig, local_dof: float | None = None
) -> tuple[Tally, float]:
    """A method's tally over the scenarios: statuses by `assess_problem`, then
    `mark_uncertain` from the covariances the ellipses use."""
    method = get_method(method_name)
    t = Tally([], [], [], [], [], [])
    t0 = time.perf_counter()
    for sc in scenarios:
        p = scenario_problem(sc, method, cfg)
        res = method.solve(p, initial_estimates(sc), cfg, None)
        x = res.estimate_m
        loc = assess_problem(p, x, uav=sc.emitter, sigma_m=SIGMA_M)
        keep = ~p.gated
        ei, ej, z = p.edge_i[keep], p.edge_j[keep], p.target_m[keep]
        sigma = range_sigma(x, ei, ej, z, 2 * int(loc.rigid.sum()) - 3)
        w = None if res.edge_weight is None else res.edge_weight[keep]
        ok = np.array([s == LOCALIZED for s in loc.status])
        tol = TOLERANCE_SIGMAS * SIGMA_M
        cov = trusted_covariances(x, ei, ej, z, sigma, w, loc.rigid, ok, tol, local_dof)
        loc = mark_uncertain(loc, std_from_cov(cov), SIGMA_M)
        ok = np.array([s == LOCALIZED for s in loc.status])
        t.statuses.append(loc.status)
        t.rmse.append(rmse(sc.truth_m, x))
        t.rmse_localized.append(rmse(sc.truth_m, x, ok))
        t.errors.append(errors_aligned_on(sc.truth_m, x, ok))
        t.flagged.append(~ok)
        t.inside.append(coverage(sc.truth_m, x, cov, on=ok)[ok])
    return t, time.perf_counter() - t0


def check(label: str, ok: bool, text: str, failed: list[str]) -> None:
    print(f"  {'PASS' if ok else 'FAIL'}  {label}: {text}")
    if not ok:
        failed.append(label)


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument(
        "--first-seed", type=int, default=0, help="seeds first..first+seeds-1 (choose on 50-99)"
    )
    ap.add_argument("--methods", default="central,dcl-mds")
    ap.add_argument(
        "--local-dof",
        type=float,
        default=None,
        help="local variance factors with this many prior dof (off by default)",
    )
    args = ap.parse_args()
    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    failed: list[str] = []
    models: list[tuple[str, ErrorModel | None, float]] = [
        ("uwb", Uwb(), 0.0),
        ("gaussian", None, SIGMA_M),
    ]
    for label, model, noise in models:
        scenarios = [
            make_scenario("random", 25, 20.0, 8.0, noise, "boundary", seed=s, errors=model)
            for s in range(args.first_seed, args.first_seed + args.seeds)
        ]
        ref = [rmse(sc.truth_m, reference_fit(sc)) for sc in scenarios]
        ref_med, ref_p90 = float(np.median(ref)), float(np.quantile(ref, 0.9))
        crlb = float(
            np.median([crlb_rmse(sc.truth_m, measured_graph(sc), SIGMA_M) for sc in scenarios])
        )
        print(
            f"== {label}: {args.seeds} seeds; reference (soft-L1 from the truth) aligned RMSE "
            f"median {ref_med:.4f} m, p90 {ref_p90:.4f} m; CRLB (sigma {SIGMA_M}) {crlb:.4f} m"
        )
        figs: dict[str, dict[str, float]] = {}
        for name in names:
            tally, secs = run(name, scenarios, SolverConfig(), args.local_dof)
            med = float(np.median(tally.rmse))
            p90_all = float(np.quantile(tally.rmse, 0.9))
            p90_loc = float(np.nanquantile(tally.rmse_localized, 0.9))
            err = np.concatenate(tally.errors)
            flag = np.concatenate(tally.flagged)
            far = err > 3 * SIGMA_M
            recall = float(flag[far].mean()) if far.any() else 1.0
            false_alarm = float((err[flag] <= SIGMA_M).mean()) if flag.any() else 0.0
            inside = float(np.concatenate(tally.inside).mean())
            unsure = np.array([s == UNCERTAIN for st in tally.statuses for s in st])
            print(
                f"  {name:<8} median {med:.4f} m ({med / ref_med:.2f}x)  p90 {p90_all:.4f} m "
                f"({p90_all / ref_p90:.2f}x), localized only {p90_loc:.4f} m "
                f"({p90_loc / ref_p90:.2f}x)  flagged {int(flag.sum())}/{flag.size}: recall "
                f"{recall:.0%} of {int(far.sum())} far, false alarms {false_alarm:.0%} "
                f"({int(unsure.sum())} uncertain: {int((unsure & far).sum())} far, "
                f"{int((unsure & (err <= SIGMA_M)).sum())} within 1 sigma)  "
                f"ellipses {inside:.1%}  [{secs:.1f} s]"
            )
            f = {
                "median": med / ref_med,
                "p90": p90_loc / ref_p90,
                "recall": recall,
                "false_alarm": false_alarm,
                "inside": inside,
            }
            if label == "gaussian":
                plain, _ = run(name, scenarios, SolverConfig(loss="plain"))
                pmed = float(np.median(plain.rmse))
                f["plain_ratio"] = med / pmed
                print(
                    f"  {name:<8} plain loss median {pmed:.4f} m: robust/plain {med / pmed:.3f}, "
                    f"robust/CRLB {med / crlb:.2f}"
                )
            figs[name] = f
        name = min(figs, key=lambda k: figs[k]["median"])
        f = figs[name]
        print(f"  best: {name}")
        check(f"{label} median", f["median"] <= 1.1, f"{f['median']:.2f}x <= 1.1x", failed)
        check(f"{label} p90 localized", f["p90"] <= 1.5, f"{f['p90']:.2f}x <= 1.5x", failed)
        check(f"{label} recall", f["recall"] >= 0.9, f"{f['recall']:.0%} >= 90%", failed)
        check(
            f"{label} false alarms",
            f["false_alarm"] <= 0.3,
            f"{f['false_alarm']:.0%} <= 30%",
            failed,
        )
        lo, hi = (0.90, 0.98) if label == "gaussian" else (0.85, 1.0)
        check(
            f"{label} ellipses",
            lo <= f["inside"] <= hi,
            f"{f['inside']:.1%} in [{lo:.0%}, {hi:.0%}]",
            failed,
        )
        if label == "gaussian":
            check(
                "gaussian robust vs plain",
                f["plain_ratio"] <= 1.02,
                f"{f['plain_ratio']:.3f} <= 1.02",
                failed,
            )
    if failed:
        print(f"FAILED: {', '.join(failed)}")
        return 1
    print("all targets PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
