"""The downlink as an autopilot wants it: each vehicle its own position in the anchored
NED frame (`dcl_gcs.frame`), at a rate of its own (up to 50 Hz, extrapolated between
ticks), with the service's HEARTBEAT (and origin) once a second.

`on_tick` runs on the engine thread: it frames the estimate and takes a snapshot of the
routes. Everything that packs and sends runs on the event loop (`run`), so the packers
and their signing streams have one thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import Callable, Mapping

import numpy as np

from bridges.autopilot import Fix
from bridges.downlink import Downlink, RouteLike
from bridges.links import Peer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate
from dcl_gcs.frame import FramedEstimate, SwarmFrame, extrapolate

MAX_RATE_HZ = 50.0
HEARTBEAT_EVERY_NS = 1_000_000_000

# sends each (link name, peer, frame) to its peer (the service's links, on the event loop)
SendFrames = Callable[[list[tuple[str, Peer, bytes]]], None]


def fixes_of(framed: FramedEstimate, ned_m: np.ndarray) -> dict[int, Fix]:
    """Robot id -> Fix from a framed estimate's positions `ned_m` (n, 3)."""
    out = {}
    for k, rid in enumerate(framed.robot_ids):
        std = None if framed.std_m is None else float(framed.std_m[k])
        n, e, d = (float(v) for v in ned_m[k])
        out[rid] = Fix(n, e, d, std, framed.reset_counter)
    return out


class AutopilotStream:
    """rate_hz: frames per second to each vehicle (0: one per tick, at the tick)."""

    def __init__(
        self,
        downlink: Downlink,
        frame: SwarmFrame,
        send: SendFrames,
        loop: asyncio.AbstractEventLoop,
        rate_hz: float = 0.0,
        tick_hz: float = 10.0,
    ) -> None:
        if not 0 <= rate_hz <= MAX_RATE_HZ:
            raise ConfigError(f"downlink rate is 0..{MAX_RATE_HZ} Hz, got {rate_hz}")
        self.downlink = downlink
        self.frame = frame
        self.send = send
        self.loop = loop
        self.rate_hz = rate_hz
        self.max_ahead_ns = int(1e9 / tick_hz)  # extrapolate at most until the next tick
        self._lock = threading.Lock()
        self._prev: FramedEstimate | None = None
        self._cur: FramedEstimate | None = None
        self._routes: Mapping[int, RouteLike] = {}
        self._last_heartbeat_ns = 0

    @property
    def latest(self) -> FramedEstimate | None:
        return self._cur

    def on_tick(
        self,
        est: Estimate,
        altitude_m: Mapping[int, float],
        routes: Mapping[int, RouteLike],
        epoch: int,
        reported_ne: Mapping[int, tuple[float, float]] | None = None,
    ) -> None:
        """A tick's estimate (engine thread): framed, and sent at once when rate_hz is 0.
        reported_ne: what vehicles report of their own position (anchors of this tick)."""
        framed = self.frame.update(est, altitude_m, epoch, reported_ne)
        with self._lock:
            self._routes = routes = dict(routes)
            if framed is None:
                return
            self._prev, self._cur = self._cur, framed
        if self.rate_hz == 0:  # this tick's frame, even if the next tick lands before it is sent
            self.loop.call_soon_threadsafe(self._send, framed, framed.ned_m, est.t_ns, routes)

    def _send_at(self, t_ns: int) -> None:
        """Extrapolated to t_ns from the last two ticks (rate_hz > 0)."""
        with self._lock:
            prev, cur, routes = self._prev, self._cur, self._routes
        if cur is not None:
            self._send(cur, extrapolate(prev, cur, t_ns, self.max_ahead_ns), t_ns, routes)

    def _send(
        self, cur: FramedEstimate, ned: np.ndarray, t_ns: int, routes: Mapping[int, RouteLike]
    ) -> None:
        frames = self.downlink.fixes(fixes_of(cur, ned), t_ns, routes)
        if t_ns - self._last_heartbeat_ns >= HEARTBEAT_EVERY_NS:
            frames += self.downlink.heartbeats(t_ns, routes)
            self._last_heartbeat_ns = t_ns
        if frames:
            self.send(frames)

    async def run(self) -> None:
        """Send at rate_hz until cancelled (only heartbeats when rate_hz is 0)."""
        period_s = 1.0 / self.rate_hz if self.rate_hz > 0 else 1.0
        nxt = time.monotonic()
        while True:
            nxt += period_s
            await asyncio.sleep(max(0.0, nxt - time.monotonic()))
            if time.monotonic() - nxt > period_s:  # fell behind: skip, never burst
                nxt = time.monotonic()
            now = time.time_ns()
            if self.rate_hz > 0:
                self._send_at(now)
            elif now - self._last_heartbeat_ns >= HEARTBEAT_EVERY_NS:
                with self._lock:
                    routes = self._routes
                frames = self.downlink.heartbeats(now, routes)
                self._last_heartbeat_ns = now
                if frames:
                    self.send(frames)

    def start(self) -> asyncio.Task[None]:
        return self.loop.create_task(self.run())

    @staticmethod
    async def stop(task: asyncio.Task[None] | None) -> None:
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
