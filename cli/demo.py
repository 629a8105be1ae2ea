"""`dcl-gcs demo`: the main job on embedded defaults — the service beside an emulated swarm."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from typing import Any

from dcl_gcs.app.config import ServiceConfig

EXAMPLES = """examples:
  dcl-gcs demo                       # 25-robot lattice + UAV, R = 0.4, noise 0.01 m; open the printed URL
  dcl-gcs demo --port 8080 --no-record
  dcl-gcs demo --duration 30         # stop by itself after 30 s
"""


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run the service with an emulated swarm (the main job)",
        description="Start the service and an emulated 25-robot lattice with a UAV over loopback UDP, record the session, print the live page's URL.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    p.add_argument(
        "--mavlink-port",
        type=int,
        default=14550,
        help="loopback UDP port between emulator and service (default 14550)",
    )
    p.add_argument(
        "--robots",
        type=int,
        default=25,
        help="robots in the lattice, the UAV node included (default 25)",
    )
    p.add_argument("--radius", type=float, default=0.4, help="sensing radius, m (default 0.4)")
    p.add_argument("--noise", type=float, default=0.01, help="range noise std, m (default 0.01)")
    p.add_argument(
        "--method",
        default="dcl-mds",
        help="localization method (default dcl-mds, the best distributed one; dcl-sparse is the paper's)",
    )
    p.add_argument("--no-record", action="store_true", help="do not record to MCAP")
    p.add_argument(
        "--record-dir", default="recordings", help="where recordings go (default ./recordings)"
    )
    p.add_argument(
        "--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)"
    )
    p.set_defaults(run=run)


async def demo(args: argparse.Namespace) -> int:
    from bridges.emulator import EmulatorConfig, run_emulator
    from dcl_gcs.app.service import live_service

    config = ServiceConfig(
        links=(f"udpin:127.0.0.1:{args.mavlink_port}",),
        port=args.port,
        radius_m=args.radius,
        method=args.method,
        record=not args.no_record,
        record_dir=args.record_dir,
    )
    emu = EmulatorConfig(robots=args.robots, radius_m=args.radius, noise_std_m=args.noise)
    service = live_service(config)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    if args.duration:
        loop.call_later(args.duration, stop.set)
    svc = await service.start(stop)
    swarm = asyncio.create_task(run_emulator(emu, f"udpout:127.0.0.1:{args.mavlink_port}", stop))
    rec = service.recording.status().path or "off"
    print(
        f"dcl-gcs demo: live page http://127.0.0.1:{service.http_port}/  "
        f"({args.robots} robots incl. 1 UAV, R = {args.radius} m, noise {args.noise} m; recording: {rec}). Ctrl-C stops.",
        flush=True,
    )
    sent = await swarm
    await svc
    m = service.session.counters
    print(
        f"dcl-gcs demo: stopped. emulator sent {sent.datagrams} datagrams; service read {m.frames}, "
        f"ticks {m.ticks}, ALE {service.session.latest_score.ale if service.session.latest_score else float('nan'):.3f}",
        file=sys.stderr,
    )
    return 0


def run(args: argparse.Namespace) -> int:
    return asyncio.run(demo(args))
