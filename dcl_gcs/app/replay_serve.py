"""`replay --serve`: the replay drives its session on the engine thread, paced, while the
API and live page serve it: the same parts as a live service, a recording for links."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.driver import RealTime
from dcl_gcs.app.engine_thread import EngineThread, new_inbox
from dcl_gcs.app.live_links import LiveLinks
from dcl_gcs.app.replay import (
    ReplayOptions,
    ReplayResult,
    Verifier,
    counted,
    ignore,
    replay_session,
)
from dcl_gcs.app.service import assemble
from logs.reader import open_session
from logs.recorder import Recorder


async def _replay(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    recorder = Recorder(options.out, {"replay": {"source": str(src)}}) if options.out else None
    log_ = open_session(src)
    session, events = replay_session(log_, options, recorder, views=True)
    result = ReplayResult(out=options.out, truncated=log_.truncated)
    verifier = Verifier(session, result) if options.verify else ignore
    pace = RealTime(options.speed or 1.0)
    ticker = EngineThread(session, counted(events, progress), pace=pace, observe=verifier)
    config = ServiceConfig(port=port, record=False)
    service = assemble(config, session, ticker, LiveLinks((), new_inbox()))
    stop = asyncio.Event()
    try:
        task = await service.start(stop)
        print(f"dcl-gcs replay: live page http://127.0.0.1:{service.http_port}/", flush=True)
        await task
    finally:
        if recorder is not None:
            recorder.close()
    result.ticks = session.counters.ticks
    result.frames = session.counters.frames
    result.method = session.engine.config.method
    if session.latest_score is not None:
        result.final_ale = session.latest_score.ale
    return result


def replay_serving(
    src: Path, options: ReplayOptions, port: int, progress: Callable[[int], None]
) -> ReplayResult:
    """Replay at options.speed (real time if max was asked) while serving on `port`."""
    return asyncio.run(_replay(src, options, port, progress))
