"""`dcl-gcs replay FILE`: re-run a recorded session through the same bridge and engine."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import parse_methods

EXAMPLES = """examples:
  dcl-gcs replay recordings/session-20261213T014854Z.mcap --verify      # bit-identical or exit 1
  dcl-gcs replay FILE --methods dcl-sparse,dcl-mds -o rerun/             # one new MCAP per method
  dcl-gcs replay FILE --alpha 0.8 --speed 10 -o rerun/
  dcl-gcs replay FILE --speed 1 --serve --port 8000                      # watch it on the live page
  dcl-gcs replay ranges.csv --methods central --radius 8 -o runs/         # a CSV: t_s,from,to,range_m[,std_m]
"""


def parse_speed(text: str) -> float | None:
    if text == "max":
        return None
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(f"speed is a factor (1, 10, ...) or max, got {text!r}") from None
    if not v > 0:
        raise ConfigError(f"speed must be positive, got {text!r}")
    return v


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="replay a recorded session (verify it, or re-run it with other parameters)",
        description="Feed a recording's raw MAVLink frames and ticks, in recorded order, through the same decoding and engine as live.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "file",
        help="an MCAP recording made by dcl-gcs serve/demo, or a CSV of ranges (t_s,from,to,range_m[,std_m])",
    )
    p.add_argument(
        "--radius",
        type=float,
        default=0.4,
        help="CSV only: sensing radius R, m (default 0.4); a recording keeps its own",
    )
    p.add_argument(
        "--tick-hz",
        type=float,
        default=10.0,
        help="CSV only: ticks per second of its time (default 10)",
    )
    p.add_argument(
        "--verify",
        action="store_true",
        help="compare every estimate with the recorded one; exit 1 on any difference",
    )
    p.add_argument(
        "--methods", help="re-run with these methods (comma list or all), one output file each"
    )
    p.add_argument("--alpha", type=float, help="re-run with this direct-edge gain")
    p.add_argument("--beta", type=float, help="re-run with this S1 gain")
    p.add_argument(
        "--iterations-per-tick", type=int, help="re-run with this many iterations per tick"
    )
    p.add_argument("--speed", default="max", help="1 (real time), 10, ... or max (default max)")
    p.add_argument("-o", "--out", help="directory for re-run recordings (default: next to FILE)")
    p.add_argument("--signing-key-file", help="the session's MAVLink signing key, if it was signed")
    p.add_argument(
        "--serve", action="store_true", help="serve the API and live page while replaying"
    )
    p.add_argument("--port", type=int, default=8000, help="HTTP port with --serve (default 8000)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from bridges.signing import load_key
    from dcl_gcs.app.replay import ReplayOptions, replay_file
    from logs.replay_source import tick_count

    src = Path(args.file)
    if not src.is_file():
        raise ConfigError(f"no such recording: {src}")
    if src.suffix.lower() == ".csv":
        return run_csv(args, src)
    base: dict[str, Any] = {}
    for name in ("alpha", "beta", "iterations_per_tick"):
        if getattr(args, name) is not None:
            base[name] = getattr(args, name)
    methods = parse_methods(args.methods) if args.methods else [None]
    rerun = bool(base) or args.methods is not None
    if args.verify and rerun:
        raise ConfigError(
            "--verify compares with the recording: drop --methods/--alpha/--beta to verify"
        )
    key = load_key(args.signing_key_file) if args.signing_key_file else None
    speed = parse_speed(args.speed)
    total = tick_count(src)
    status = 0
    for method in methods:
        overrides = dict(base, **({"method": method} if method else {}))
        out = None
        if rerun:
            out_dir = Path(args.out) if args.out else src.parent
            out_dir.mkdir(parents=True, exist_ok=True)
            tag = "-".join(f"{k}{v}" for k, v in sorted(overrides.items()))
            out = out_dir / f"{src.stem}.replay-{tag}.mcap"
        options = ReplayOptions(
            verify=args.verify, overrides=overrides, speed=speed, signing_key=key, out=out
        )
        with tqdm(
            total=total,
            unit="tick",
            desc=method or "replay",
            file=sys.stderr,
            disable=args.no_progress,
            delay=0.5,
        ) as bar:
            if args.serve:
                from dcl_gcs.app.replay_serve import replay_serving

                result = replay_serving(src, options, args.port, bar.update)
            else:
                result = replay_file(src, options, progress=bar.update)
        line = (
            f"{src.name}: {result.ticks} ticks, {result.frames} raw reads, method {result.method}, "
            f"{result.recorded_s:.1f} s recorded in {result.wall_s:.2f} s ({result.speedup:.0f}x)"
        )
        if result.final_ale is not None:
            line += f", final ALE {result.final_ale:.3f}"
        if result.truncated:
            line += " [file was cut: replayed what was complete]"
        if out is not None:
            line += f" -> {out}"
        print(line)
        if args.verify:
            if result.compared == 0:
                print(
                    "verify: FAILED: the recording holds no estimates to compare", file=sys.stderr
                )
                status = 1
            elif result.mismatches:
                print(
                    f"verify: FAILED: {result.mismatches} of {result.compared} estimates differ; first at {result.first_mismatch}",
                    file=sys.stderr,
                )
                status = 1
            else:
                print(f"verify: OK, {result.compared} estimates bit-identical")
    return status


def run_csv(args: argparse.Namespace, src: Path) -> int:
    """Localize from a CSV of ranges (logs.csv_ranges), a tick every 1/tick_hz of its time."""
    from itertools import chain

    from dcl_gcs.app.driver import drive
    from dcl_gcs.app.session import Session
    from dcl_gcs.engine import EngineConfig, Localizer
    from dcl_gcs.solver import SolverConfig
    from dcl_gcs.timeline import with_ticks
    from logs.csv_ranges import csv_ranges
    from logs.recorder import Recorder

    if args.verify or args.serve:
        raise ConfigError("a CSV holds no estimates to verify or pace: drop --verify/--serve")
    out_dir = Path(args.out) if args.out else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    period_ns = round(1e9 / args.tick_hz)
    for method in parse_methods(args.methods) if args.methods else ["dcl-mds"]:
        solver = SolverConfig(alpha=args.alpha or 0.5, beta=args.beta or 0.5)
        engine = EngineConfig(method=method, solver=solver, radius_m=args.radius)
        out = out_dir / f"{src.stem}.{method}.mcap" if out_dir is not None else None
        rec = Recorder(out, {"replay": {"source": str(src)}}) if out is not None else None
        session = Session(Localizer(engine), None, rec, args.iterations_per_tick or 20, views=False)
        reports = csv_ranges(src)
        first = next(reports, None)
        if first is None:
            raise ConfigError(f"{src}: no ranges in the file")
        events = with_ticks(chain([first], reports), period_ns, first.t_ns + period_ns)
        try:
            run = drive(session, chain([session.start_control(first.t_ns)], events))
        finally:
            if rec is not None:
                rec.close()
        c = session.counters
        rejected = ", ".join(f"{k} {v}" for k, v in sorted(c.rejected.items())) or "none"
        print(
            f"{src.name}: {method}: {c.ranges} ranges ({rejected} rejected), "
            f"{len(session.engine.robot_ids)} robots, {c.ticks} ticks over {run.span_s:.1f} s "
            f"in {run.wall_s:.2f} s, residual {session.engine.residual_m:.4f} m"
            + (f" -> {out}" if out is not None else "")
        )
    return 0
