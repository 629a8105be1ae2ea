"""Load cases: the soak (200 robots and a UAV through the real service, recorded) and the
WebSocket churn (clients connecting and leaving in a loop, a few never reading)."""

from __future__ import annotations

import asyncio
import contextlib
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from bridges.emulator import EmulatorConfig, EmulatorStats, run_emulator
from campaign.errors import need
from campaign.harness import free_udp_port, rss_bytes
from campaign.registry import case
from campaign.report import Row, row
from campaign.sizes import Sizes
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service

SOAK_RADIUS_M = 0.15  # 1 m square, as benchmarks/bench_service_load.py
MEMORY_TOLERANCE = 0.10


def _recorded_counts(path: Path) -> dict[str, int]:
    """Messages per topic from the finished file's summary (the real mcap reader)."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        return {}
    counts = summary.statistics.channel_message_counts
    return {summary.channels[cid].topic: n for cid, n in counts.items()}


def emulate(emu: EmulatorConfig, url: str, duration_s: float) -> EmulatorStats:
    """The emulator for duration_s in this process (run in a child process)."""
    return asyncio.run(run_emulator(emu, url, asyncio.Event(), duration_s=duration_s))


async def _soak(sizes: Sizes, record_dir: Path) -> dict[str, Any]:
    udp = free_udp_port()
    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{udp}",),
        port=0,
        record=True,
        record_dir=str(record_dir),
        radius_m=SOAK_RADIUS_M,
    )
    service = live_service(cfg)
    stop = asyncio.Event()
    task = await service.start(stop)
    tick_wall: list[float] = []
    service.session.subscribers.append(lambda est, score: tick_wall.append(time.monotonic()))
    emu = EmulatorConfig(
        formation="random",
        robots=sizes.soak_robots + 1,
        radius_m=SOAK_RADIUS_M,
        noise_std_m=0.01,
        seed=0,
    )
    rss: list[tuple[float, int]] = []
    t0 = time.monotonic()

    async def sample() -> None:
        while not stop.is_set():
            rss.append((time.monotonic() - t0, rss_bytes()))
            await asyncio.sleep(1.0)

    sampler = asyncio.create_task(sample())
    # The swarm is other machines: it runs in its own process, not on the service's GIL.
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        job = pool.submit(emulate, emu, f"udpout:127.0.0.1:{udp}", sizes.soak_s)
        stats = await asyncio.wrap_future(job)
    await asyncio.sleep(0.5)  # let the last datagrams land
    rec = need(service.recording.recorder, "the service started without a recorder")
    path = rec.path
    stop.set()
    await task
    await sampler
    health = rec.health
    sess = service.session
    ingest = need(sess.report(time.time_ns()), "the service has no MAVLink ingest")
    period_s = 1.0 / cfg.tick_hz
    late_ms = (np.diff(tick_wall) - period_s) * 1e3 if len(tick_wall) > 1 else np.zeros(1)
    return {
        "sent": stats.datagrams,
        "ranges_sent": stats.ranges,
        "read": sess.counters.frames,
        "ranges_in": sess.counters.ranges,
        "seq_lost": ingest.lost,
        "rejected": dict(ingest.rejected),
        "ticks": sess.counters.ticks,
        "late_ticks": service.ticker.late_ticks,
        "tick_late_p99_ms": float(np.percentile(late_ms, 99)),
        "tick_late_max_ms": float(late_ms.max()),
        "rss": rss,
        "recorded": _recorded_counts(path),
        "recorder_ok": health.ok,
        "recorder_failures": health.write_failures,
        "emulator_max_lag_ms": stats.max_lag_ms,
    }


@case("load")
def soak(sizes: Sizes) -> Row:
    """200 robots + a UAV at 10 Hz through the real service over UDP, recorded."""
    with tempfile.TemporaryDirectory(prefix="dcl-soak-") as tmp:
        f = asyncio.run(_soak(sizes, Path(tmp)))
    rss = f.pop("rss")
    warm_s = min(max(5.0, 0.25 * sizes.soak_s), 0.5 * sizes.soak_s)
    after = [b for t, b in rss if t >= warm_s]
    warm_b = after[0] if after else 0
    growth = (max(after) - warm_b) / warm_b if warm_b else 0.0
    f["rss_warm_mib"] = round(warm_b / 2**20, 1)
    f["rss_end_mib"] = round(after[-1] / 2**20, 1) if after else 0.0
    f["rss_growth_pct"] = round(100 * growth, 2)
    rec = f["recorded"]
    failed = []
    if f["read"] != f["sent"]:
        failed.append(f"read {f['read']} of {f['sent']} datagrams")
    if f["seq_lost"]:
        failed.append(f"{f['seq_lost']} frames missing by sequence")
    late = f["late_ticks"] > 0.01 * f["ticks"] or f["tick_late_p99_ms"] > 1e3 / 10
    if late and sizes.judge_timing:
        failed.append(f"{f['late_ticks']} late ticks, p99 {f['tick_late_p99_ms']:.1f} ms")
    if len(after) < 2:
        failed.append("too few RSS samples after warm-up")
    if growth > MEMORY_TOLERANCE:
        failed.append(f"RSS grew {100 * growth:.1f}% after warm-up")
    if rec.get("/mavlink/raw") != f["read"] or rec.get("/ticks") != f["ticks"]:
        failed.append(f"recording holds {rec.get('/mavlink/raw')} raw / {rec.get('/ticks')} ticks")
    if not f["recorder_ok"]:
        failed.append("recorder failed")
    lost = (
        f"{f['sent'] - f['read']} datagrams, {f['seq_lost']} frames by sequence, "
        f"{f['read'] - rec.get('/mavlink/raw', 0)} unrecorded; RSS {f['rss_warm_mib']} -> "
        f"{f['rss_end_mib']} MiB ({f['rss_growth_pct']:+.1f}%)"
    )
    return row(
        "soak",
        "load",
        f"{sizes.soak_robots} robots + 1 UAV (random, R = {SOAK_RADIUS_M} m) at 10 Hz over "
        "loopback UDP into the real service, recording on; sent vs ingested vs recorded, "
        f"tick lateness (p99 {f['tick_late_p99_ms']:.1f} ms), RSS after {warm_s:.0f} s warm-up",
        f"{sizes.soak_s / 60:g} min, {f['sent']} datagrams, {f['ranges_sent']} ranges, "
        f"{f['ticks']} ticks",
        lost,
        failed,
        f,
        sizes.long,
    )


# -- WebSocket churn -------------------------------------------------------------------------
async def _reader(url: str, times: list[float], stop: asyncio.Event) -> None:
    from websockets.asyncio.client import connect

    async with connect(url, max_size=None) as ws:
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(ws.recv(), 0.5)
                times.append(time.monotonic())


async def _churner(url: str, k: int) -> int:
    """Connect, read a message or two, leave (every third one drops the TCP connection)."""
    from websockets.asyncio.client import connect

    ws = await connect(url, max_size=None, open_timeout=10)
    got = 0
    try:
        for _ in range(1 + k % 2):
            await asyncio.wait_for(ws.recv(), 5)
            got += 1
    finally:
        if k % 3 == 0:
            ws.transport.abort()
        else:
            await ws.close()
    return got


async def _ws_churn(sizes: Sizes) -> dict[str, Any]:
    from websockets.asyncio.client import connect

    udp = free_udp_port()
    service = live_service(ServiceConfig(links=(f"udpin:127.0.0.1:{udp}",), port=0, record=False))
    stop = asyncio.Event()
    task = await service.start(stop)
    emu_stop = asyncio.Event()
    emu = asyncio.create_task(
        run_emulator(
            EmulatorConfig(robots=25, noise_std_m=0.01), f"udpout:127.0.0.1:{udp}", emu_stop
        )
    )
    url = f"ws://127.0.0.1:{service.http_port}/api/v1/stream"
    hub = service.hub
    await asyncio.sleep(1.0)
    tasks_before = len(asyncio.all_tasks())
    rss_before = rss_bytes()
    silent = [await connect(url, max_size=None, max_queue=1) for _ in range(5)]
    times: list[list[float]] = [[] for _ in range(3)]
    rstop = asyncio.Event()
    readers = [asyncio.create_task(_reader(url, t, rstop)) for t in times]
    await asyncio.sleep(0.5)
    t_start = time.monotonic()
    received = 0
    errors = 0
    for _ in range(sizes.ws_rounds):
        got = await asyncio.gather(
            *(_churner(url, k) for k in range(sizes.ws_clients)), return_exceptions=True
        )
        received += sum(g for g in got if isinstance(g, int))
        errors += sum(1 for g in got if not isinstance(g, int))
    churn_s = time.monotonic() - t_start
    await asyncio.sleep(1.0)
    during = len(hub.subscribers)
    dropped_silent = sum(s.dropped for s in hub.subscribers)
    rstop.set()
    await asyncio.gather(*readers)
    for ws in silent:
        ws.transport.abort()
    await asyncio.sleep(1.5)
    after = len(hub.subscribers)
    gaps = [float(np.max(np.diff(t))) for t in times if len(t) > 1]
    f = {
        "connections": sizes.ws_clients * sizes.ws_rounds,
        "churn_s": round(churn_s, 2),
        "messages_to_churners": received,
        "client_errors": errors,
        "subscribers_with_8_open": during,
        "subscribers_after_all_left": after,
        "dropped_for_silent": dropped_silent,
        "reader_max_gap_s": round(max(gaps), 3) if gaps else None,
        "reader_messages": [len(t) for t in times],
        "late_ticks": service.ticker.late_ticks,
        "rss_growth_mib": round((rss_bytes() - rss_before) / 2**20, 1),
        "tasks_leaked": len(asyncio.all_tasks()) - tasks_before,
    }
    emu_stop.set()
    await emu
    stop.set()
    await task
    return f


@case("load")
def ws_churn(sizes: Sizes) -> Row:
    """Clients connecting and leaving in a loop beside 5 that never read and 3 that do."""
    f = asyncio.run(_ws_churn(sizes))
    failed = []
    if f["client_errors"]:
        failed.append(f"{f['client_errors']} churn clients failed")
    if f["subscribers_with_8_open"] != 8 or f["subscribers_after_all_left"] != 0:
        failed.append(
            f"hub held {f['subscribers_with_8_open']} (8 open), "
            f"{f['subscribers_after_all_left']} after all left"
        )
    if f["reader_max_gap_s"] is None or (f["reader_max_gap_s"] > 1.0 and sizes.judge_timing):
        failed.append(f"a reading client waited {f['reader_max_gap_s']} s")
    if f["tasks_leaked"] > 0:
        failed.append(f"{f['tasks_leaked']} tasks leaked")
    return row(
        "ws_churn",
        "load",
        f"{sizes.ws_clients} WebSocket clients connect, read 1-2 ticks and leave (a third "
        "drop TCP), in rounds, beside 5 that never read and 3 that read throughout",
        f"{f['connections']} connections in {f['churn_s']} s",
        f"{f['subscribers_after_all_left']} subscribers leaked, {max(f['tasks_leaked'], 0)} tasks; "
        f"reading clients' longest wait {f['reader_max_gap_s']} s; "
        f"{f['dropped_for_silent']} ticks dropped (oldest first) for the silent ones",
        failed,
        f,
        sizes.long,
    )
