"""dcl-mds against central on 200 random formations, and dcl-mds at 2,000 and 10,000 robots
(issue 12), measured here.

1. The suite: `--formations` (default 200) random formations in a 20 m square, seeded by
   their index: sizes 25, 50, 100, 200, 400 (in turn), R = 1.0, 1.25 or 1.5 times the GGR
   threshold, the UAV at the boundary node, errors Gaussian (std 0.05 or 0.15 m) or `uwb`
   (in alternate blocks of 15 formations, one per size and radius). Each formation is solved by `central` and `dcl-mds` from the
   seed's random start (`initial_estimates`), on a Dask LocalCluster of `--workers` (2).
   Figures: the ALE ratio dcl-mds / central, the fraction of runs at most 1.02x and the
   worst ratio. Targets: >= 98% at most 1.02x, none above 1.2x.
2. Scale: `--sizes` (default 2000,10000) random robots in a square of side growing as
   sqrt(n) (the density of 100 robots in a 20 m square), R = the GGR threshold, Gaussian noise
   0.05 m, one seed; dcl-mds from the random start; its aligned RMSE against the CRLB
   (`sparse_crlb_rmse`: the bound of `dcl_gcs.metrics.crlb_rmse`, computed with a sparse
   factorization so that it fits in memory at 10,000 robots). Target: <= 1.2x.

Every target is printed PASS or FAIL; exit 1 if any fails.

    .venv/bin/python benchmarks/bench_formations.py [--formations 200] [--workers 2]
        [--sizes 2000,10000] [--skip-suite] [--skip-scale] [--crlb-m BOUND]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass

import numpy as np

SIDE_M = 20.0
SIZES = (25, 50, 100, 200, 400)
RADIUS_FACTORS = (1.0, 1.25, 1.5)
GAUSSIAN_STD_M = (0.05, 0.15)
RHS_BLOCK = 1000  # columns per sparse solve in sparse_crlb_rmse
SCALE_DENSITY = 100 / (20.0 * 20.0)  # robots per m^2 in the scale runs
SCALE_RADIUS_FACTOR = 1.0  # R at the GGR threshold: the sparsest connected case


@dataclass(frozen=True)
class Case:
    """One formation of the suite (all it takes to rebuild it)."""

    index: int
    n_robots: int
    radius_m: float
    errors: str  # "uwb" or "gaussian"
    noise_m: float


def suite_cases(count: int) -> list[Case]:
    """The suite's formations: sizes in turn, radius factors and error models interleaved."""
    from dcl_gcs.scenario import ggr_threshold

    out = []
    for k in range(count):
        n = SIZES[k % len(SIZES)]
        factor = RADIUS_FACTORS[(k // len(SIZES)) % len(RADIUS_FACTORS)]
        uwb = (k // (len(SIZES) * len(RADIUS_FACTORS))) % 2 == 1
        noise = GAUSSIAN_STD_M[(k // 2) % len(GAUSSIAN_STD_M)]
        out.append(
            Case(
                k,
                n,
                factor * ggr_threshold(n, SIDE_M),
                "uwb" if uwb else "gaussian",
                0.0 if uwb else noise,
            )
        )
    return out


def run_case(case: Case) -> tuple[int, float, float, float, float]:
    """(index, central ALE, dcl-mds ALE, central s, dcl-mds s) of one formation."""
    from dcl_gcs.error_models import Uwb
    from dcl_gcs.methods import get_method
    from dcl_gcs.metrics import ale
    from dcl_gcs.scenario import make_scenario
    from dcl_gcs.solver import SolverConfig
    from dcl_gcs.trials import initial_estimates, scenario_problem

    sc = make_scenario(
        "random",
        case.n_robots,
        SIDE_M,
        case.radius_m,
        case.noise_m,
        "boundary",
        seed=case.index,
        errors=Uwb() if case.errors == "uwb" else None,
    )
    cfg = SolverConfig()
    out: list[float] = []
    secs: list[float] = []
    for name in ("central", "dcl-mds"):
        method = get_method(name)
        t0 = time.perf_counter()
        res = method.solve(scenario_problem(sc, method, cfg), initial_estimates(sc), cfg, None)
        secs.append(time.perf_counter() - t0)
        out.append(ale(sc.truth_m, res.estimate_m))
    return case.index, out[0], out[1], secs[0], secs[1]


def check(label: str, ok: bool, text: str, failed: list[str]) -> None:
    print(f"  {'PASS' if ok else 'FAIL'}  {label}: {text}")
    if not ok:
        failed.append(label)


def suite(count: int, workers: int, failed: list[str]) -> None:
    from experiments.runner import dask_client

    cases = suite_cases(count)
    t0 = time.perf_counter()
    with dask_client(None, workers) as client:
        rows = client.gather(client.map(run_case, cases, pure=False))
    secs = time.perf_counter() - t0
    rows.sort()
    ratio = np.array([r[2] / r[1] if r[1] > 0 else 1.0 for r in rows])
    within = float(np.mean(ratio <= 1.02))
    print(
        f"== suite: {count} formations on {workers} workers in {secs:.0f} s; dcl-mds/central "
        f"ALE median {np.median(ratio):.3f}, p98 {np.quantile(ratio, 0.98):.3f}, "
        f"max {ratio.max():.3f}; dcl-mds better than 0.98x in {np.mean(ratio < 0.98):.0%}"
    )
    by = {c.index: c for c in cases}
    for r, q in zip(rows, ratio, strict=True):
        if q > 1.02:
            c = by[r[0]]
            print(
                f"  worse: formation {c.index} ({c.n_robots} robots, R {c.radius_m:.2f} m, "
                f"{c.errors} {c.noise_m:g}): ALE {r[2]:.1f} vs {r[1]:.1f} ({q:.2f}x)"
            )
    tc, tm = sum(r[3] for r in rows), sum(r[4] for r in rows)
    print(f"  solve time summed over formations: central {tc:.0f} s, dcl-mds {tm:.0f} s")
    check("suite <= 1.02x", within >= 0.98, f"{within:.1%} of runs >= 98%", failed)
    check("suite worst", float(ratio.max()) <= 1.2, f"{ratio.max():.3f}x <= 1.2x", failed)


def scale(sizes: list[int], failed: list[str], crlb_m: float | None = None) -> None:
    """dcl-mds from the random start at each size against the CRLB; crlb_m: the bound of a
    previous run of the same formation (one size only), which saves its sparse LU (minutes
    at 10,000 robots)."""
    from dcl_gcs.methods import get_method
    from dcl_gcs.metrics import aligned_rmse
    from dcl_gcs.scenario import ggr_threshold, make_scenario
    from dcl_gcs.solver import SolverConfig
    from dcl_gcs.trials import initial_estimates, measured_graph, scenario_problem

    method = get_method("dcl-mds")
    cfg = SolverConfig()
    for n in sizes:
        side = float(np.sqrt(n / SCALE_DENSITY))
        sc = make_scenario(
            "random",
            n,
            side,
            SCALE_RADIUS_FACTOR * ggr_threshold(n, side),
            0.05,
            "boundary",
            seed=n,
        )
        p = scenario_problem(sc, method, cfg)
        t0 = time.perf_counter()
        res = method.solve(p, initial_estimates(sc), cfg, None)
        secs = time.perf_counter() - t0
        got = aligned_rmse(sc.truth_m, res.estimate_m)
        g = measured_graph(sc)
        bound = crlb_m if crlb_m else sparse_crlb_rmse(sc.truth_m, g.edge_i, g.edge_j, 0.05)
        print(
            f"== scale: {n} robots, side {side:.0f} m, R {sc.radius_m:.2f} m: dcl-mds RMSE "
            f"{got:.4f} m after {res.iterations} iterations ({secs:.0f} s), CRLB {bound:.4f} m"
        )
        check(f"{n} robots vs CRLB", got <= 1.2 * bound, f"{got / bound:.2f}x <= 1.2x", failed)


def sparse_crlb_rmse(
    truth_m: np.ndarray, edge_i: np.ndarray, edge_j: np.ndarray, std_m: float
) -> float:
    """`crlb_rmse` without the dense (2n, 2n) pseudo-inverse: with G (2n, 3) an orthonormal
    basis of the gauge (two translations, the rotation), tr(pinv(J)) = tr((J + G G^T)^-1) - 3;
    the inverse's diagonal comes from sparse LU solves of J + G G^T (the low-rank term by
    Woodbury), RHS_BLOCK columns at a time."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    x = np.asarray(truth_m, dtype=float)
    n = x.shape[0]
    u = x[edge_i] - x[edge_j]
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    m = edge_i.size
    rows = np.repeat(np.arange(m), 4)
    cols = np.column_stack([2 * edge_i, 2 * edge_i + 1, 2 * edge_j, 2 * edge_j + 1]).ravel()
    vals = np.column_stack([u[:, 0], u[:, 1], -u[:, 0], -u[:, 1]]).ravel()
    a = sp.csr_matrix((vals, (rows, cols)), shape=(m, 2 * n))
    fim = (a.T @ a).tocsc() / (std_m * std_m)
    c = x - x.mean(axis=0)
    g = np.zeros((2 * n, 3))
    g[0::2, 0] = 1.0
    g[1::2, 1] = 1.0
    g[0::2, 2], g[1::2, 2] = -c[:, 1], c[:, 0]
    g, _ = np.linalg.qr(g)
    # (J + G G^T)^-1 = B^-1 - B^-1 G (I + G^T B^-1 G)^-1 G^T B^-1 with B = J + eps I
    eps = 1e-12 * float(fim.diagonal().mean())
    lu = splu(
        (fim + eps * sp.identity(2 * n, format="csc")).tocsc(),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    bg = lu.solve(g)
    core = np.linalg.inv(np.eye(3) + g.T @ bg)
    diag = np.empty(2 * n)
    for start in range(0, 2 * n, RHS_BLOCK):
        stop = min(start + RHS_BLOCK, 2 * n)
        e = np.zeros((2 * n, stop - start))
        e[np.arange(start, stop), np.arange(stop - start)] = 1.0
        diag[start:stop] = np.diag(lu.solve(e)[start:stop])
    low = np.einsum("ij,jk,ik->i", bg, core, bg)
    return float(np.sqrt(max(float(np.sum(diag - low)) - 3.0, 0.0) / n))


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--formations", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sizes", default="2000,10000")
    ap.add_argument("--skip-suite", action="store_true")
    ap.add_argument("--skip-scale", action="store_true")
    ap.add_argument("--crlb-m", type=float, default=None, help="a known bound (one size)")
    args = ap.parse_args()
    failed: list[str] = []
    if not args.skip_suite:
        suite(args.formations, args.workers, failed)
    if not args.skip_scale:
        scale([int(s) for s in args.sizes.split(",") if s.strip()], failed, args.crlb_m)
    if failed:
        print(f"FAILED: {', '.join(failed)}")
        return 1
    print("all targets PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
