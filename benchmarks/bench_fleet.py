"""`dcl-gcs analyze` over a fleet of recordings on Dask: 2 local workers against 1.

--files small recordings (the golden session's synthetic swarm, 16 robots, --ticks ticks
each, with truth) are written once; then `analyze_fleet` runs on a LocalCluster of 1 and of
2 worker processes (cluster start included: what a user waits for; also the analysis alone, on clusters
already up; the workers' forkserver is started once before, as a first cluster), and, as the reference,
the files one after another in this process (`logs.analysis.analyze`). Target: 2 workers at
least 1.7x faster than 1.

Run: .venv/bin/python benchmarks/bench_fleet.py [--files 100] [--ticks 60]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests.logs.make_golden


def _summary(files: list) -> list[tuple[str, str, float, float]]:
    return [(f.path.name, r.method, r.final_ale, r.final_rmse_m) for f in files for r in f.runs]


def main() -> None:
    from cli.analyze import FLEET_PRELOAD, analyze_on
    from experiments.runner import dask_client
    from logs.analysis import AnalysisOptions, analyze
    from tests.logs.make_golden import build_session

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=100)
    ap.add_argument("--ticks", type=int, default=60)
    args = ap.parse_args()
    opts = AnalysisOptions(progress=False)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        paths = [
            str(build_session(Path(d) / f"s{k:03d}.mcap", args.ticks)) for k in range(args.files)
        ]
        print(f"wrote {args.files} recordings in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        t0 = time.perf_counter()
        ref = analyze(paths, opts)
        here_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        with dask_client(None, 1, preload=FLEET_PRELOAD):  # starts the forkserver, once
            pass
        warm_s = time.perf_counter() - t0
        times, work = {}, {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            with dask_client(None, workers, preload=FLEET_PRELOAD) as client:
                t1 = time.perf_counter()
                got = analyze_on(client, paths, opts)
                work[workers] = time.perf_counter() - t1
            times[workers] = time.perf_counter() - t0
            if _summary(got) != _summary(ref):
                raise RuntimeError(f"{workers} workers gave another analysis")
    out = {
        "files": args.files,
        "ticks": args.ticks,
        "in_process_s": here_s,
        "forkserver_start_s": warm_s,
        "one_worker_s": times[1],
        "two_workers_s": times[2],
        "speedup_2_over_1": times[1] / times[2],
        "one_worker_analysis_s": work[1],
        "two_workers_analysis_s": work[2],
        "analysis_speedup_2_over_1": work[1] / work[2],
    }
    ok = out["speedup_2_over_1"] >= 1.7
    print(f"forkserver and a first 1-worker cluster (not in the ratio): {warm_s:.1f} s")
    print(
        f"analyze {args.files} recordings: {here_s:.1f} s in process, {times[1]:.1f} s on 1 Dask "
        f"worker, {times[2]:.1f} s on 2: x{out['speedup_2_over_1']:.2f} "
        f"[{'PASS' if ok else 'FAIL'} >= 1.70]; the analysis alone (clusters up): "
        f"{work[1]:.1f} s / {work[2]:.1f} s = x{out['analysis_speedup_2_over_1']:.2f}"
    )
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    (res / "bench_fleet.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
