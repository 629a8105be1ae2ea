"""`dcl-gcs serve`: the localization service (MAVLink links in, REST/WebSocket/live page out)."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from typing import Any

from dcl_gcs.app.config import DEFAULT_LINK, ServiceConfig, load_config
from dcl_gcs.methods import METHODS

EXAMPLES = f"""examples:
  dcl-gcs serve                                  # {DEFAULT_LINK}, http://127.0.0.1:8000
  dcl-gcs serve --link udpin:0.0.0.0:14550 --link tcpin:0.0.0.0:5760 --method central
  dcl-gcs serve --config gcs.toml --token-file token.txt
  DCL_GCS_TICK_HZ=20 dcl-gcs serve --no-record

Settings come from defaults < --config TOML ([service] table) < DCL_GCS_* environment
variables (e.g. DCL_GCS_METHOD, DCL_GCS_LINKS=a,b) < flags. Changes through the API
(PUT /api/v1/engine/config, reset, recording) need the bearer token.
"""


def add_service_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("service")
    g.add_argument("--config", metavar="FILE.toml", help="settings file ([service] table)")
    g.add_argument(
        "--link",
        dest="links",
        action="append",
        metavar="URL",
        help=f"MAVLink link, repeatable (default {DEFAULT_LINK})",
    )
    g.add_argument("--host", help="HTTP bind address (default 127.0.0.1)")
    g.add_argument("--port", type=int, help="HTTP port (default 8000; 0 picks a free one)")
    g.add_argument("--tick-hz", type=float, help="engine ticks per second (default 10)")
    g.add_argument(
        "--iterations-per-tick", type=int, help="solver iterations per tick (default 20)"
    )
    g.add_argument(
        "--method", choices=list(METHODS), help="localization method (default dcl-sparse)"
    )
    g.add_argument("--alpha", type=float, help="direct-edge gain (default 0.5)")
    g.add_argument("--beta", type=float, help="S1-edge gain (default 0.5)")
    g.add_argument(
        "--radius", dest="radius_m", type=float, help="sensing radius R, m (default 0.4)"
    )
    g.add_argument(
        "--edge-ttl",
        dest="edge_ttl_s",
        type=float,
        help="drop an edge unheard for this long, s (default 5)",
    )
    g.add_argument(
        "--record",
        dest="record",
        action="store_true",
        default=None,
        help="record the session to MCAP (default)",
    )
    g.add_argument("--no-record", dest="record", action="store_false", help="do not record")
    g.add_argument("--record-dir", help="where recordings go (default ./recordings)")
    g.add_argument(
        "--record-max-mb", type=float, help="start a new part file at this size, MB (default 512)"
    )
    g.add_argument(
        "--record-max-s", type=float, help="start a new part file after this long, s (default 3600)"
    )
    g.add_argument(
        "--record-budget-mb",
        type=float,
        help="disk budget of the recording directory, MB (default 10000)",
    )
    g.add_argument(
        "--record-when-full",
        choices=("delete-oldest", "stop"),
        help="at the budget: delete the oldest recordings (default) or stop recording "
        "(health turns degraded)",
    )
    g.add_argument("--token-file", help="file holding the API bearer token (or set DCL_GCS_TOKEN)")
    g.add_argument(
        "--protect-reads", action="store_true", default=None, help="reads need the token too"
    )
    g.add_argument(
        "--open-reads",
        action="store_true",
        default=None,
        help="serve reads without the token even when --host is not loopback (anyone who "
        "reaches the port sees the swarm)",
    )
    g.add_argument(
        "--allowed-host",
        dest="allowed_hosts",
        action="append",
        metavar="NAME",
        help="a Host name requests may use, repeatable (default the loopback names; * any); "
        "other names get 400, which stops DNS rebinding",
    )
    g.add_argument(
        "--allowed-origin",
        dest="allowed_origins",
        action="append",
        metavar="URL",
        help="another web origin whose pages may open the WebSocket, repeatable "
        "(the live page's own origin always may)",
    )
    g.add_argument("--max-body-kb", type=int, help="largest request body, KB (default 64)")
    g.add_argument(
        "--signing-key-file", help="32-byte MAVLink 2 signing key (raw or hex); enables signing"
    )
    g.add_argument(
        "--signing-key-env", metavar="VAR", help="environment variable holding the signing key"
    )
    g.add_argument(
        "--down-after",
        dest="down_after_s",
        type=float,
        help="a vehicle is down after this much silence, s (default 5)",
    )
    g.add_argument(
        "--downlink",
        action="store_true",
        default=None,
        help="send each vehicle its estimate (VISION_POSITION_ESTIMATE), in the anchored "
        "NED frame, with the service's HEARTBEAT (docs/AUTOPILOTS.md)",
    )
    g.add_argument(
        "--anchor",
        dest="anchors",
        action="append",
        metavar="ID:N,E",
        help="a robot with a known position (north, east m), repeatable: two or more fix the "
        "swarm frame (three not on a line also fix its mirror)",
    )
    g.add_argument(
        "--frame-from-uav",
        action="store_true",
        default=None,
        help="the UAVs' own LOCAL_POSITION_NED (from their GPS or flow) anchor the frame; "
        "never with a UAV that fuses this downlink (it would report our estimate back)",
    )
    g.add_argument(
        "--frame-toward",
        type=int,
        metavar="ID",
        help="without anchors: the UAV at the origin, north towards this robot (default the "
        "lowest other id)",
    )
    g.add_argument(
        "--downlink-message",
        choices=("vision", "odometry"),
        help="VISION_POSITION_ESTIMATE (default) or ODOMETRY (ArduPilot prefers it)",
    )
    g.add_argument(
        "--downlink-hz",
        type=float,
        help="downlink frames per second per vehicle, up to 50, extrapolated between ticks "
        "(default 0: one per tick)",
    )
    g.add_argument(
        "--heartbeat-type",
        choices=("gcs", "onboard"),
        help="the MAV_TYPE of the service's HEARTBEAT (default gcs)",
    )
    g.add_argument(
        "--origin",
        metavar="LAT,LON[,ALT]",
        help="where the frame's origin is on Earth: sent as SET_GPS_GLOBAL_ORIGIN with the "
        "downlink (ArduPilot without GPS needs it) and used by --forward-positions",
    )
    g.add_argument(
        "--forward",
        action="append",
        metavar="URL",
        help="relay the vehicles' MAVLink traffic to another ground station, repeatable "
        "(e.g. udpout:127.0.0.1:14551); nothing it sends is relayed back",
    )
    g.add_argument(
        "--forward-positions",
        action="store_true",
        default=None,
        help="also send each estimate to the --forward stations as GLOBAL_POSITION_INT "
        "from that vehicle's id, around --origin",
    )
    g.add_argument(
        "--foxglove-port",
        type=int,
        metavar="PORT",
        help="serve the live swarm to the Foxglove app on this port (e.g. 8765; 0 any free)",
    )


def config_from(args: argparse.Namespace, **overrides: Any) -> ServiceConfig:
    keys = (
        "links", "host", "port", "tick_hz", "iterations_per_tick", "method", "alpha", "beta", "radius_m",
        "edge_ttl_s", "record", "record_dir", "token_file", "protect_reads", "signing_key_file",
        "signing_key_env", "down_after_s", "downlink", "open_reads", "allowed_hosts",
        "allowed_origins", "max_body_kb", "record_max_mb", "record_max_s", "record_budget_mb",
        "record_when_full", "anchors", "frame_toward", "frame_from_uav", "downlink_message", "downlink_hz",
        "heartbeat_type", "origin", "forward", "forward_positions", "foxglove_port",
    )  # fmt: skip
    flags = {k: getattr(args, k, None) for k in keys}
    flags.update(overrides)
    return load_config(args.config, None, flags)


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run the localization service",
        description="Listen on MAVLink links, localize the swarm every tick, serve REST, WebSocket and a live map.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_service_options(p)
    p.set_defaults(run=run)


async def serve(config: ServiceConfig, announce: bool = True) -> int:
    from dcl_gcs.app.service import live_service

    service = live_service(config)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    task = await service.start(stop)
    if announce:
        rec = service.recording.status().path or "off"
        print(
            f"dcl-gcs serving http://{config.host}:{service.http_port}/  links: {', '.join(config.links)}  recording: {rec}",
            flush=True,
        )
    await task
    print("dcl-gcs: stopped cleanly", file=sys.stderr, flush=True)
    return 0


def run(args: argparse.Namespace) -> int:
    return asyncio.run(serve(config_from(args)))
