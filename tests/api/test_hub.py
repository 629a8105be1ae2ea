"""The hub: every subscriber gets each message; a full queue drops its oldest, counted."""

from __future__ import annotations

import asyncio

from api.hub import Hub


def test_fan_out_and_drop_oldest() -> None:
    async def go() -> None:
        hub = Hub(maxsize=3)
        fast, slow = hub.subscribe(), hub.subscribe()
        for k in range(5):
            hub.publish(f"m{k}")
            if k < 4:
                assert await fast.queue.get() == f"m{k}"
        assert hub.published == 5
        assert fast.dropped == 0 and fast.queue.qsize() == 1
        assert slow.dropped == 2
        assert [slow.queue.get_nowait() for _ in range(3)] == ["m2", "m3", "m4"]
        hub.unsubscribe(slow)
        hub.unsubscribe(slow)  # idempotent
        hub.publish("m5")
        assert hub.subscribers == {fast}

    asyncio.run(go())
