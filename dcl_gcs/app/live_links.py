"""The service's MAVLink links: what they receive goes to the engine's inbox (stamped on
arrival, never decoded on the event loop), one queue per sender so that a flood from one
cannot starve the others; what the service sends goes out to the peer it is for."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable

from bridges.links import Link, OnClose, Peer, open_link
from dcl_gcs.app.engine_thread import Inbox
from dcl_gcs.events import RawFrame

log = logging.getLogger(__name__)


class LiveLinks:
    """on_close(link, peer): a stream connection ended (runs on the event loop)."""

    def __init__(self, urls: Iterable[str], inbox: Inbox, on_close: OnClose | None = None) -> None:
        self.urls = tuple(urls)
        self.inbox = inbox
        self.on_close = on_close
        self.links: dict[str, Link] = {}

    @property
    def open_count(self) -> int:
        return len(self.links)

    @property
    def dropped(self) -> int:
        """Datagrams refused because their sender's inbox queue was full (a flood)."""
        return sum(self.inbox.drops().values())

    def _on_data(self, data: bytes, link: str, peer: Peer) -> None:
        self.inbox.put((link, peer), RawFrame(time.time_ns(), link, data, peer))

    async def open(self) -> None:
        for url in self.urls:
            link = await open_link(url, self._on_data, self.on_close)
            self.links[link.name] = link

    def send_to(self, frames: list[tuple[str, Peer, bytes]]) -> None:
        """Send each frame to its peer on its link (call on the event loop)."""
        for name, peer, frame in frames:
            link = self.links.get(name)
            if link is not None:
                link.send_to(frame, peer)

    async def close(self) -> None:
        for link in self.links.values():
            await link.close()
        self.links.clear()
