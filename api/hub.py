"""Fan-out of per-tick messages to WebSocket clients, each with a bounded drop-oldest queue.

`publish` never blocks and never waits on a client: a slow client loses its oldest
messages (counted), the engine and the other clients go on. A tick computed on another
thread is published with `publish_from_thread`.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field


@dataclass(eq=False)
class Subscriber:
    queue: asyncio.Queue[str]
    dropped: int = 0
    sent: int = 0


@dataclass
class Hub:
    maxsize: int = 16
    subscribers: set[Subscriber] = field(default_factory=set)
    published: int = 0

    def subscribe(self) -> Subscriber:
        sub = Subscriber(asyncio.Queue(maxsize=self.maxsize))
        self.subscribers.add(sub)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        self.subscribers.discard(sub)

    def publish_from_thread(self, loop: asyncio.AbstractEventLoop, text: str) -> None:
        """Queue `text` from another thread (the engine's): handed to `loop`, never blocks."""
        loop.call_soon_threadsafe(self.publish, text)

    def publish(self, text: str) -> None:
        """Queue `text` for every client (call from the event loop's thread)."""
        self.published += 1
        for sub in self.subscribers:
            if sub.queue.full():
                sub.queue.get_nowait()
                sub.dropped += 1
            sub.queue.put_nowait(text)
