"""The service's consumers beyond the API, built from its config: the autopilot downlink
(`--downlink`), other ground stations (`--forward`), the live Foxglove server
(`--foxglove-port`). `Service.run` starts and stops them."""

from __future__ import annotations

import asyncio
import logging
import time
from typing import TYPE_CHECKING

from bridges.autopilot import GeoOrigin
from bridges.autopilot_stream import AutopilotStream, SendFrames, fixes_of
from bridges.downlink import Downlink
from bridges.forward import MapPositions
from bridges.forwarding import Forwarding
from bridges.ingest import Ingest
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.session import Session
from dcl_gcs.events import Estimate, RangeReport, TruthSample
from dcl_gcs.frame import SwarmFrame

if TYPE_CHECKING:
    from logs.foxglove_live import FoxgloveLive

log = logging.getLogger(__name__)


def _origin(config: ServiceConfig) -> GeoOrigin | None:
    geo = config.geo_origin()
    return None if geo is None else GeoOrigin(*geo)


def autopilot_stream(
    config: ServiceConfig, session: Session, send: SendFrames, loop: asyncio.AbstractEventLoop
) -> AutopilotStream | None:
    """The downlink (--downlink): each vehicle its own position in the anchored frame."""
    if not (config.downlink and isinstance(session.ingest, Ingest)):
        return None
    downlink = Downlink(
        session.ingest,
        session.ingest.config.signing_key,
        message=config.downlink_message,
        heartbeat_type=config.heartbeat_type,
        origin=_origin(config),
    )
    frame = SwarmFrame(config.frame_spec())
    return AutopilotStream(downlink, frame, send, loop, config.downlink_hz, config.tick_hz)


def forwarding(
    config: ServiceConfig, session: Session, loop: asyncio.AbstractEventLoop
) -> Forwarding | None:
    """--forward: the vehicles' traffic (and, with --forward-positions, the estimates as
    map positions) to other ground stations."""
    if not config.forward:
        return None
    origin = _origin(config)
    positions = (
        MapPositions(origin, time.time_ns()) if config.forward_positions and origin else None
    )
    fwd = Forwarding(config.forward, loop, positions)
    if positions is not None:
        frame = SwarmFrame(config.frame_spec())

        def on_tick(est: Estimate, score: object) -> None:
            heights = session.altitudes_m(est.robot_ids)
            framed = frame.update(est, heights, session.epoch)
            if framed is not None:
                fixes = fixes_of(framed, framed.ned_m)
                loop.call_soon_threadsafe(fwd.send_positions, fixes, est.t_ns)

        session.subscribers.append(on_tick)
    return fwd


def foxglove_live(config: ServiceConfig, session: Session) -> FoxgloveLive:
    """--foxglove-port: the live Foxglove server, fed on the engine thread like the recorder."""
    from logs.foxglove_live import FoxgloveLive

    live = FoxgloveLive(config.host, config.foxglove_port, SwarmFrame(config.frame_spec()))

    def on_event(ev: object) -> None:
        if isinstance(ev, RangeReport | TruthSample):
            live.event(ev)

    session.listeners.append(on_event)
    session.subscribers.append(lambda est, score: live.estimate(est, est.std_m))
    log.info("Foxglove live on ws://%s:%d", config.host, live.port)
    return live
