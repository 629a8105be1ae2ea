"""Make the golden session `tests/logs/data/golden_session.mcap` and its expected figures.

A seeded synthetic session: a 16-robot lattice (side 1 m, R = 0.5 m, range noise 0.01 m,
the UAV at a corner), ranges from `dcl_gcs.trials.measured_graph`, fed to
`dcl_gcs.engine.Localizer` at 10 Hz for 6 s (20 iterations a tick), with ground truth every
second, link statistics, and a reconfigure from dcl-sparse to baseline at 4 s. No raw
MAVLink frames (the bridge is not needed): replay uses the recorded RangeReports.

Regenerate only on purpose:  .venv/bin/python -m tests.logs.make_golden
"""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from dcl_gcs.engine import EngineConfig, Localizer
from dcl_gcs.events import RangeReport, TruthSample, VehicleSeen
from dcl_gcs.scenario import make_scenario
from dcl_gcs.solver import SolverConfig
from dcl_gcs.trials import measured_graph
from logs.recorder import Recorder

DATA = Path(__file__).parent / "data"
GOLDEN = DATA / "golden_session.mcap"
EXPECTED = DATA / "golden_session.expected.json"

T0_NS = 1_700_000_000_000_000_000
TICK_NS = 100_000_000
TICKS = 60
ITERATIONS = 20
SWITCH_TICK = 40
LINK = "udp:14550"


def engine_config_dict(cfg: EngineConfig) -> dict[str, Any]:
    d = asdict(cfg)
    d["solver"] = asdict(cfg.solver)
    return d


def engine_config_from(d: dict[str, Any]) -> EngineConfig:
    return EngineConfig(**{**d, "solver": SolverConfig.from_dict(d["solver"])})


def build_session(path: Path, ticks: int = TICKS) -> Path:
    """Record the seeded synthetic session to `path`."""
    sc = make_scenario(n_robots=16, radius_m=0.5, noise_std_m=0.01, emitter="boundary", seed=3)
    graph = measured_graph(sc)
    ids = [k + 1 for k in range(sc.n_nodes)]
    uav = ids[sc.emitter] if sc.emitter is not None else None
    cfg = EngineConfig(
        method="dcl-sparse", solver=SolverConfig(iterations=ITERATIONS), radius_m=sc.radius_m
    )
    loc = Localizer(cfg)
    meta = {
        "config": {
            "method": cfg.method,
            "radius_m": str(cfg.radius_m),
            "source": "tests/logs/make_golden.py",
        },
        "software": {"name": "dcl-gcs", "version": "golden"},
    }
    with Recorder(path, meta, flush_interval_s=0) as rec:
        rec.control(T0_NS, "reconfigure", engine_config_dict(cfg))
        for rid in ids:
            seen = VehicleSeen(T0_NS, rid, rid == uav, LINK)
            rec.event(seen)
            loc.add_robot(rid, seen.is_uav)
        for k in range(ticks):
            t = T0_NS + (k + 1) * TICK_NS
            if k % 10 == 0:
                for rid, (x, y) in zip(ids, sc.truth_m, strict=True):
                    rec.event(TruthSample(t - 2_000_000, rid, float(x), float(y)))
            if k == SWITCH_TICK:
                cfg = replace(cfg, method="baseline")
                loc.reconfigure(cfg)
                rec.control(t - 1_500_000, "reconfigure", engine_config_dict(cfg))
            for e, (i, j) in enumerate(zip(graph.edge_i, graph.edge_j, strict=True)):
                r = RangeReport(
                    t - 1_000_000 + e, ids[i], ids[j], float(graph.range_m[e]), sc.noise_std_m, LINK
                )
                rec.event(r)
                loc.add_range(r)
            rec.tick(t, ITERATIONS)
            rec.estimate(loc.step(ITERATIONS, t))
            if k % 10 == 9:
                n = (k + 1) * graph.n_edges
                rec.stats(
                    t,
                    {
                        "links": {LINK: {"packets": n, "lost": 0, "loss_pct": 0.0}},
                        "vehicles": len(ids),
                    },
                )
    return path


def expected_figures(path: Path) -> dict[str, Any]:
    from logs.analysis import AnalysisOptions, analyze
    from logs.report import figures

    return figures(analyze([path], AnalysisOptions(progress=False)))


def main() -> None:
    DATA.mkdir(parents=True, exist_ok=True)
    build_session(GOLDEN)
    EXPECTED.write_text(json.dumps(expected_figures(GOLDEN), indent=2, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN} ({GOLDEN.stat().st_size} bytes) and {EXPECTED}")


if __name__ == "__main__":
    main()
