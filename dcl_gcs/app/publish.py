"""What each tick sends out: the WebSocket message (built and encoded on the event loop, once
per tick and form for every client of that form, so that the tick does not wait for it), the
downlink frames and the periodic link statistics record (taken on the engine thread)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Mapping

from api.columns import ColumnStream
from api.hub import Hub
from api.shaping import tick_message
from api.views import TickMessage
from bridges.autopilot_stream import AutopilotStream
from dcl_gcs.app.backend import up_by_id
from dcl_gcs.app.session import Session
from dcl_gcs.engine import EdgeTable
from dcl_gcs.events import Estimate
from dcl_gcs.scoring import Scored


class Publisher:
    """Subscribed to the session (runs on the engine thread after each tick).

    autopilot: the downlink (each vehicle its own estimate in the anchored NED frame, sent
    on the event loop at its own rate; None: no downlink); frame_from_uav: the UAVs' own
    LOCAL_POSITION_NED reports anchor that frame. on_tick: called with each tick's message
    on the event loop.
    """

    def __init__(
        self,
        session: Session,
        hub: Hub,
        loop: asyncio.AbstractEventLoop,
        stats_every_s: float = 1.0,
        autopilot: AutopilotStream | None = None,
        frame_from_uav: bool = False,
    ) -> None:
        self.session = session
        self.hub = hub
        self.loop = loop
        self.autopilot = autopilot
        self.frame_from_uav = frame_from_uav
        self.stats_every_ns = int(stats_every_s * 1e9)
        self._last_stats_ns = 0
        self.columns = ColumnStream()
        self.on_tick: list[Callable[[TickMessage], None]] = []
        session.subscribers.append(self)

    def __call__(self, est: Estimate, score: Scored | None) -> None:
        view = self.session.view
        if self.hub.subscribers or self.on_tick:  # nobody listening: nothing to build
            # the estimate, its score and the view are immutable: safe to read on the loop
            up = up_by_id(view.vehicles)
            self.loop.call_soon_threadsafe(self._send, est, score, up, view.edge_table)
        if self.autopilot is not None:
            self._to_autopilots(self.autopilot, est)
        rec = self.session.recorder
        if (
            rec is not None
            and view.ingest is not None
            and est.t_ns - self._last_stats_ns >= self.stats_every_ns
        ):
            rec.stats(est.t_ns, view.ingest.as_dict())
            self._last_stats_ns = est.t_ns

    def _send(
        self,
        est: Estimate,
        score: Scored | None,
        up: Mapping[int, bool],
        edges: EdgeTable,
    ) -> None:
        """On the event loop: one message per form that someone reads, encoded once, queued
        for every client of that form (the default form's edge views are built here, not on
        the engine thread; the columns form reads the edges' arrays)."""
        hub = self.hub
        if hub.wants("tick") or self.on_tick:
            msg = tick_message(est, score, up, edges.views)
            if hub.wants("tick"):
                hub.publish(msg.to_json())
            for fn in self.on_tick:
                fn(msg)
        if hub.wants("columns"):
            hub.publish(self.columns.message(est, score, up, edges), "columns")

    def _to_autopilots(self, stream: AutopilotStream, est: Estimate) -> None:
        ingest = self.session.ingest
        live = ingest.routes(est.t_ns) if ingest is not None else {}
        reported = {}
        if self.frame_from_uav and ingest is not None:
            local = ingest.local_position_m
            reported = {u: ne for u in est.uav_ids if (ne := local(u)) is not None}
        altitude = self.session.altitudes_m(est.robot_ids)
        stream.on_tick(est, altitude, live, self.session.epoch, reported)
