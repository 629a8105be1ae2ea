"""What each tick sends out, built on the engine thread and handed to the event loop:
the WebSocket message, the downlink frames, the periodic link statistics record."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from typing import Any

from api.hub import Hub
from bridges.downlink import DownlinkEncoder
from dcl_gcs.app.session import Scored, Session, SessionView
from dcl_gcs.events import Estimate


def tick_message(view: SessionView) -> dict[str, Any]:
    """The WebSocket message of a tick's view (also what the live page draws)."""
    est, score = view.estimate, view.score
    if est is None:
        raise ValueError("the view holds no estimate yet")
    up = {v["system_id"]: v["up"] for v in view.vehicles}
    uav = set(est.uav_ids)
    ids = est.robot_ids
    index = {r: k for k, r in enumerate(ids)}
    edges = [[e.a, e.b] for e in view.edges if e.a in index and e.b in index]
    return {
        "type": "tick",
        "t_ns": est.t_ns,
        "tick": est.tick,
        "method": est.method,
        "robots": [
            {
                "id": r,
                "x_m": float(est.position_m[k, 0]),
                "y_m": float(est.position_m[k, 1]),
                "kind": "UAV" if r in uav else "UGV",
                "up": bool(up.get(r, True)),
            }
            for k, r in enumerate(ids)
        ],
        "edges": edges,
        "aligned": None
        if score is None
        else [{"id": r, "x_m": x, "y_m": y} for r, (x, y) in score.aligned_m.items()],
        "truth": None
        if score is None
        else [{"id": r, "x_m": x, "y_m": y} for r, (x, y) in score.truth_m.items()],
        "ale": None if score is None else score.ale,
        "rmse_m": None if score is None else score.rmse_m,
        "iterations": est.iterations,
        "residual_m": est.residual_m,
    }


class Publisher:
    """Subscribed to the session (runs on the engine thread after each tick).

    send: sends downlink frames (called on the loop); None: no downlink.
    """

    def __init__(
        self,
        session: Session,
        hub: Hub,
        loop: asyncio.AbstractEventLoop,
        send: Callable[[list[bytes]], None] | None = None,
        stats_every_s: float = 1.0,
    ) -> None:
        self.session = session
        self.hub = hub
        self.loop = loop
        self.send = send
        self.downlink = DownlinkEncoder() if send is not None else None
        self.stats_every_ns = int(stats_every_s * 1e9)
        self._last_stats_ns = 0
        self.on_tick: list[Callable[[dict[str, Any]], None]] = []
        session.subscribers.append(self)

    def __call__(self, est: Estimate, score: Scored | None) -> None:
        msg = tick_message(self.session.view)
        self.loop.call_soon_threadsafe(self.hub.publish, json.dumps(msg))
        for fn in self.on_tick:
            fn(msg)
        if self.downlink is not None and self.send is not None:
            frames = [
                self.downlink.encode_estimate(
                    rid, float(est.position_m[k, 0]), float(est.position_m[k, 1]), est.t_ns
                )
                for k, rid in enumerate(est.robot_ids)
            ]
            self.loop.call_soon_threadsafe(self.send, frames)
        rec = self.session.recorder
        if rec is not None and est.t_ns - self._last_stats_ns >= self.stats_every_ns:
            rec.stats(est.t_ns, self.session.stats(est.t_ns))
            self._last_stats_ns = est.t_ns
