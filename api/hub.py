"""Fan-out of per-tick messages to WebSocket clients, each with a bounded drop-oldest queue.

`publish` never blocks and never waits on a client: a slow client loses its oldest
messages (counted), the engine and the other clients go on. A tick computed on another
thread is published with `publish_from_thread`.

Each client reads one form of the stream (`FORMATS`: "tick", the default `TickMessage`, or
"columns", `api.columns`); a message goes to the clients of its form, and `wants(form)` says
whether anyone would get it (a form nobody reads is never built).
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

FORMATS = ("tick", "columns")


@dataclass(eq=False)
class Subscriber:
    queue: asyncio.Queue[str]
    dropped: int = 0
    sent: int = 0
    format: str = "tick"


@dataclass
class Hub:
    maxsize: int = 16
    subscribers: set[Subscriber] = field(default_factory=set)
    published: int = 0

    def subscribe(self, format: str = "tick") -> Subscriber:
        sub = Subscriber(asyncio.Queue(maxsize=self.maxsize), format=format)
        self.subscribers.add(sub)
        return sub

    def wants(self, format: str) -> bool:
        """Whether a client reads this form of the stream."""
        return any(sub.format == format for sub in self.subscribers)

    def unsubscribe(self, sub: Subscriber) -> None:
        self.subscribers.discard(sub)

    def publish_from_thread(
        self, loop: asyncio.AbstractEventLoop, text: str, format: str = "tick"
    ) -> None:
        """Queue `text` from another thread (the engine's): handed to `loop`, never blocks."""
        loop.call_soon_threadsafe(self.publish, text, format)

    def publish(self, text: str, format: str = "tick") -> None:
        """Queue `text` for every client of its form (call from the event loop's thread)."""
        self.published += 1
        for sub in self.subscribers:
            if sub.format != format:
                continue
            if sub.queue.full():
                sub.queue.get_nowait()
                sub.dropped += 1
            sub.queue.put_nowait(text)
