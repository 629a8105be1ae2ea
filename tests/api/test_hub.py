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


def test_publish_from_another_thread() -> None:
    import threading

    async def go() -> None:
        hub = Hub(maxsize=4)
        sub = hub.subscribe()
        loop = asyncio.get_running_loop()

        def send() -> None:
            for k in range(3):
                hub.publish_from_thread(loop, f"m{k}")

        sender = threading.Thread(target=send)
        sender.start()
        got = [await asyncio.wait_for(sub.queue.get(), 10) for _ in range(3)]
        sender.join()
        assert got == ["m0", "m1", "m2"] and hub.published == 3

    asyncio.run(go())


def test_each_client_gets_the_form_it_reads() -> None:
    async def go() -> None:
        hub = Hub()
        assert not hub.wants("tick") and not hub.wants("columns")
        full, lean = hub.subscribe(), hub.subscribe("columns")
        assert hub.wants("tick") and hub.wants("columns")
        hub.publish("full")
        hub.publish("lean", "columns")
        assert [full.queue.get_nowait()] == ["full"] and full.queue.empty()
        assert [lean.queue.get_nowait()] == ["lean"] and lean.queue.empty()
        hub.unsubscribe(full)
        assert not hub.wants("tick") and hub.wants("columns")

    asyncio.run(go())
