"""`replay --serve`: the replay drives a session while the API and live page serve it."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from pathlib import Path

from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.replay import Replayer, ReplayOptions, ReplayResult
from dcl_gcs.app.service import Service
from logs.reader import open_session
from logs.recorder import Recorder
from logs.replay_source import Tick, iter_session_events


async def _replay(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    service = Service(ServiceConfig(port=port, record=False))
    stop = asyncio.Event()
    task = await service.start(stop, live=False)
    print(f"dcl-gcs replay: live page http://127.0.0.1:{service.http_port}/", flush=True)
    recorder = Recorder(options.out, {"replay": {"source": str(src)}}) if options.out else None
    replayer = Replayer(options, recorder)
    replayer.on_session = service.attach
    speed = options.speed or 1.0
    t0 = time.perf_counter()
    origin: tuple[float, int] | None = None
    log_ = open_session(src)
    try:
        for ev in iter_session_events(log_):
            if isinstance(ev, Tick):
                if origin is None:
                    origin = (time.perf_counter(), ev.t_ns)
                delay = origin[0] + (ev.t_ns - origin[1]) / 1e9 / speed - time.perf_counter()
                await asyncio.sleep(max(delay, 0.0))  # also lets the HTTP server run
            replayer.step(ev)
            if isinstance(ev, Tick):
                progress(1)
    finally:
        if recorder is not None:
            recorder.close()
        stop.set()
        await task
    result = replayer.finish()
    result.wall_s = time.perf_counter() - t0
    result.truncated = log_.truncated
    result.out = options.out
    return result


def replay_serving(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    """Replay at options.speed (real time if max was asked) while serving on `port`."""
    return asyncio.run(_replay(src, options, port, progress))
