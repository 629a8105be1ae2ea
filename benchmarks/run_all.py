"""Run every benchmark in this folder, one after another, and keep each one's output in
benchmarks/results/NAME.txt (figures and PASS/FAIL lines; see docs/BENCHMARKS.md).

    .venv/bin/python benchmarks/run_all.py [--only kernel,ingest]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--only", help="comma list of benchmark names (bench_NAME.py)")
    args = ap.parse_args()
    names = sorted(p.stem.removeprefix("bench_") for p in HERE.glob("bench_*.py"))
    if args.only:
        wanted = [n.strip() for n in args.only.split(",")]
        unknown = sorted(set(wanted) - set(names))
        if unknown:
            print(
                f"unknown benchmark(s): {', '.join(unknown)}; have {', '.join(names)}",
                file=sys.stderr,
            )
            return 2
        names = wanted
    out_dir = HERE / "results"
    out_dir.mkdir(exist_ok=True)
    failed = []
    for name in names:
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, str(HERE / f"bench_{name}.py")], capture_output=True, text=True
        )
        text = proc.stdout + (proc.stderr if proc.returncode else "")
        (out_dir / f"{name}.txt").write_text(text)
        print(text.rstrip())
        print(f"   ({time.perf_counter() - t0:.0f} s, exit {proc.returncode})", flush=True)
        if proc.returncode or "FAIL" in proc.stdout:
            failed.append(name)
    print(
        f"\n{len(names) - len(failed)} of {len(names)} benchmarks met their targets"
        + (f"; not: {', '.join(failed)}" if failed else "")
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
