"""`--forward URL`: the links to other ground stations and what goes out on them.

Runs on the event loop: `relay(data)` is handed what the session accepted from a vehicle
(through `Session.taps`, on the engine thread, posted here); what the other stations send
is counted and dropped, never fed to the engine nor relayed.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Iterable

from bridges.autopilot import Fix
from bridges.forward import MapPositions, Relay
from bridges.links import Link, Peer, open_link

log = logging.getLogger(__name__)


class Forwarding:
    def __init__(
        self,
        urls: Iterable[str],
        loop: asyncio.AbstractEventLoop,
        positions: MapPositions | None = None,
    ) -> None:
        self.urls = tuple(urls)
        self.loop = loop
        self.relay = Relay()
        self.positions = positions
        self.links: list[Link] = []
        self.ignored_bytes = 0

    def _ignore(self, data: bytes, link: str, peer: Peer) -> None:
        self.ignored_bytes += len(data)

    async def open(self) -> None:
        for url in self.urls:
            self.links.append(await open_link(url, self._ignore))

    def tap(self, data: bytes, link: str) -> None:
        """What a vehicle sent (engine thread): relayed on the event loop."""
        self.loop.call_soon_threadsafe(self._relay, data)

    def _relay(self, data: bytes) -> None:
        for frame in self.relay.frames(data, time.monotonic_ns()):
            for link in self.links:
                link.send(frame)

    def send_positions(self, fixes: dict[int, Fix], t_ns: int) -> None:
        """Each estimate as GLOBAL_POSITION_INT from its vehicle (event loop)."""
        if self.positions is None:
            return
        for rid, fix in sorted(fixes.items()):
            frame = self.positions.frame(rid, fix, t_ns)
            if frame is not None:
                self.relay.remember(frame, time.monotonic_ns())  # never relayed back
                for link in self.links:
                    link.send(frame)

    async def close(self) -> None:
        for link in self.links:
            await link.close()
        self.links.clear()
