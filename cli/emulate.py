"""`dcl-gcs emulate`: a swarm of MAVLink vehicles sending ranges, for when none are at hand."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from cli.options import add_scenario_options
from dcl_gcs.errors import ConfigError

DEFAULT_URL = "udpout:127.0.0.1:14550"

EXAMPLES = f"""examples:
  dcl-gcs emulate                                   # 25-robot lattice + UAV to {DEFAULT_URL}
  dcl-gcs emulate --robots 100 --formation random --radius 0.3 --noise 0.02 --rate 5
  dcl-gcs emulate --loss 5 --latency-ms 20 --jitter-ms 10 --motion rotate --speed 0.05
  dcl-gcs emulate --uav-altitude 2 --signing-key-file swarm.key --duration 60
  dcl-gcs emulate --to tcp:127.0.0.1:5760           # or tcpin:HOST:PORT, /dev/ttyUSB0:57600
  dcl-gcs emulate --robots 10000 --formation random --side 100 --radius 1.5 --rate 1 --gateways 4

Beyond 249 robots, --gateways N sends the robots' ranges through N gateways (DCL_RANGE_BATCH
with 32-bit node ids from --first-node-id); UAVs stay MAVLink vehicles of their own.

Ground truth goes out as DCL_GROUND_TRUTH from system id 250 (--no-truth to leave it out).
Ctrl-C stops it and prints what was sent.
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="emulate a MAVLink swarm (UGVs + UAVs) that reports inter-robot ranges",
        description="Emulate a swarm: each robot and UAV is a MAVLink system sending "
        "HEARTBEATs (1 Hz) and DCL_RANGE reports to a connection string.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scenario_options(p)
    g = p.add_argument_group("emulator")
    g.add_argument(
        "--to", default=DEFAULT_URL, metavar="URL", help=f"where to send (default {DEFAULT_URL})"
    )
    g.add_argument("--uavs", type=int, default=1, help="number of UAVs (default 1; 0 for none)")
    g.add_argument(
        "--uav-altitude",
        type=float,
        default=0.0,
        metavar="M",
        help="UAV altitude, m (default 0, as the paper)",
    )
    g.add_argument(
        "--rate",
        type=float,
        default=10.0,
        metavar="HZ",
        help="range reports per vehicle per second (default 10)",
    )
    g.add_argument(
        "--loss", type=float, default=0.0, metavar="PCT", help="packet loss, %% (default 0)"
    )
    g.add_argument("--latency-ms", type=float, default=0.0, help="added latency, ms (default 0)")
    g.add_argument(
        "--jitter-ms", type=float, default=0.0, help="added jitter U(0, J), ms (default 0)"
    )
    g.add_argument(
        "--motion",
        choices=("none", "translate", "rotate", "walk"),
        default="none",
        help="formation motion (default none)",
    )
    g.add_argument(
        "--speed", type=float, default=0.0, metavar="M/S", help="motion speed, m/s (default 0)"
    )
    g.add_argument(
        "--signing-key-file",
        metavar="FILE",
        help="sign every frame with this 32-byte key (raw or hex)",
    )
    g.add_argument(
        "--signing-key-env",
        metavar="VAR",
        help="read the signing key (64 hex digits) from this variable",
    )
    g.add_argument(
        "--gateways",
        type=int,
        default=0,
        metavar="N",
        help="report the robots' ranges through N gateways, by node id (default 0: every "
        "robot its own MAVLink system, at most 249)",
    )
    g.add_argument(
        "--first-node-id",
        type=int,
        default=1000,
        metavar="ID",
        help="node id of the first robot behind the gateways (default 1000)",
    )
    g.add_argument("--no-truth", action="store_true", help="do not send the ground-truth stream")
    g.add_argument(
        "--truth-at-range-rate",
        action="store_true",
        help="send ground truth with every range cycle (default 1 Hz): scoring of moving "
        "robots interpolates between samples",
    )
    g.add_argument(
        "--seed", type=int, default=0, help="random seed (formation, noise, loss; default 0)"
    )
    g.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: until Ctrl-C)",
    )
    g.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def config_from(args: argparse.Namespace) -> Any:
    from bridges.emulator import EmulatorConfig
    from bridges.signing import load_key
    from dcl_gcs.scenario import parse_emitter

    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise ConfigError(f"--duration must be a positive number of seconds, got {args.duration}")
    key = load_key(args.signing_key_file, args.signing_key_env)
    return EmulatorConfig(
        formation=args.formation,
        robots=args.robots,
        side_m=args.side,
        radius_m=args.radius,
        uav=parse_emitter(args.uav),
        uavs=args.uavs if parse_emitter(args.uav) != "none" else 0,
        noise_std_m=args.noise,
        rate_hz=args.rate,
        loss_pct=args.loss,
        latency_ms=args.latency_ms,
        jitter_ms=args.jitter_ms,
        motion=args.motion,
        speed_m_s=args.speed,
        uav_altitude_m=args.uav_altitude,
        signing_key=key,
        seed=args.seed,
        truth=not args.no_truth,
        truth_hz=args.rate if args.truth_at_range_rate else 1.0,
        gateways=args.gateways,
        first_node_id=args.first_node_id,
    )


async def _main(config: Any, url: str, duration_s: float | None) -> Any:
    import asyncio
    import signal

    from bridges.emulator import run_emulator
    from bridges.links import parse_url

    parse_url(url)  # a bad string fails before anything starts
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        return await run_emulator(config, url, stop, duration_s)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)


def run(args: argparse.Namespace) -> int:
    import asyncio

    from bridges.links import parse_url

    parse_url(args.to)
    config = config_from(args)
    swarm_desc = config.scenario().describe()
    via = f" through {config.gateways} gateways" if config.gateways else ""
    print(
        f"emulating {swarm_desc['robots']} vehicles ({config.uavs} UAV){via} to {args.to} at "
        f"{config.rate_hz:g} Hz; Ctrl-C to stop",
        file=sys.stderr,
    )
    stats = asyncio.run(_main(config, args.to, args.duration))
    if args.json:
        json.dump(stats.as_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        s = stats
        print(
            f"sent {s.frames} frames ({s.ranges} ranges, {s.heartbeats} heartbeats, {s.truth} truth) "
            f"in {s.datagrams} datagrams over {s.duration_s:.1f} s; dropped {s.dropped} on purpose; "
            f"max lag {s.max_lag_ms:.1f} ms"
        )
    return 0
