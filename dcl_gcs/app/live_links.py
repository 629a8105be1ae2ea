"""The service's MAVLink links: what they receive goes to the engine's inbox (stamped on
arrival, never decoded on the event loop); what the service sends goes out on them."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable

from bridges.links import Link, open_link
from dcl_gcs.app.engine_thread import Inbox
from dcl_gcs.events import RawFrame

log = logging.getLogger(__name__)


class LiveLinks:
    def __init__(self, urls: Iterable[str], inbox: Inbox) -> None:
        self.urls = tuple(urls)
        self.inbox = inbox
        self.links: list[Link] = []

    @property
    def open_count(self) -> int:
        return len(self.links)

    def _on_data(self, data: bytes, link: str) -> None:
        self.inbox.put(link, RawFrame(time.time_ns(), link, data))

    async def open(self) -> None:
        for url in self.urls:
            self.links.append(await open_link(url, self._on_data))

    def send_all(self, frames: list[bytes]) -> None:
        """Send every frame on every link (call on the event loop)."""
        for link in self.links:
            for frame in frames:
                link.send(frame)

    async def close(self) -> None:
        for link in self.links:
            await link.close()
        self.links.clear()
