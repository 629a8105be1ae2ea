"""Cost of the console page: the service's tick time with 5 pages open at 200 robots, against
no page, measured in the same run (alternating rounds); and the page's own frame times.

The swarm runs in its own process (as other machines would); the pages are tabs of one
headless Chromium (Debian's, driven by Playwright). Figures:
- tick p99 (engine time per tick) and late ticks, pages vs none: the ratio is the cost;
- the same with n headless clients that stream and poll as a page does (no browser): the
  service's own cost, apart from a browser's CPU on the same cores;
- in the page: the time to draw a tick (map + charts, p50/p99/max), and the gaps between
  animation frames of a probe loop (p99/max: what a user feels as jank).

    .venv/bin/python benchmarks/bench_console.py [--robots 200] [--pages 5] [--seconds 15]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import threading
import time
import urllib.request
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _service_run import emulate  # noqa: E402

from bridges.emulator import EmulatorConfig  # noqa: E402
from tests.e2e.browser import ARGS, CHROMIUM  # noqa: E402
from tests.e2e.conftest import LiveService, live_config  # noqa: E402

PROBE = """(() => { const gaps = []; let last = performance.now();
  function f(t) { gaps.push(t - last); last = t; requestAnimationFrame(f); }
  requestAnimationFrame(f); window.__gaps = gaps; })()"""


def q(values: list[float], p: float) -> float | None:
    return float(np.quantile(np.asarray(values), p)) if values else None


class Streams:
    """`n` clients that ask of the service what a console page does (the WebSocket stream
    and the page's polls), without a browser: the service's own cost of n pages."""

    POLLS = (("/api/v1/robots", 3.0), ("/api/v1/health", 3.0), ("/api/v1/metrics", 3.0),
             ("/api/v1/graph", 10.0), ("/api/v1/session", 5.0))  # fmt: skip

    def __init__(self, base: str, n: int) -> None:
        self.base, self.n = base, n
        self.received = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self._thread.start()

    async def _main(self) -> None:
        import websockets

        async def stream() -> None:
            async with websockets.connect(self.base.replace("http", "ws") + "/api/v1/stream") as ws:
                while not self._stop.is_set():
                    try:
                        await asyncio.wait_for(ws.recv(), 0.5)
                        self.received += 1
                    except TimeoutError:
                        pass

        async def poll(path: str, every_s: float) -> None:
            while not self._stop.is_set():
                await asyncio.to_thread(lambda: urllib.request.urlopen(self.base + path).read())
                await asyncio.sleep(every_s)

        jobs = [stream() for _ in range(self.n)]
        jobs += [poll(path, every) for _ in range(self.n) for path, every in self.POLLS]
        await asyncio.gather(*jobs)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10)


def one_streams_round(emu: EmulatorConfig, n: int, seconds: float, warm_s: float) -> dict[str, Any]:
    cfg = live_config("/tmp", radius_m=emu.radius_m)
    svc = LiveService(cfg, None).start()
    link = cfg.links[0].replace("udpin:", "udpout:")
    try:
        with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
            job = pool.submit(emulate, emu, link, warm_s + seconds + 1.0)
            clients = Streams(svc.url, n)
            time.sleep(warm_s)
            start = len(svc.service.ticker.durations_s())
            late0 = svc.service.ticker.late_ticks
            time.sleep(seconds)
            ticks = svc.service.ticker.durations_s()[start:]
            late = svc.service.ticker.late_ticks - late0
            clients.stop()
            job.result()
    finally:
        svc.stop()
    ms = [t * 1e3 for t in ticks]
    return {"pages": 0, "headless_clients": n, "ticks": len(ms), "tick_ms_p50": q(ms, 0.5),
            "tick_ms_p99": q(ms, 0.99), "late_ticks": late, "messages": clients.received}  # fmt: skip


def one_round(emu: EmulatorConfig, pages: int, seconds: float, warm_s: float) -> dict[str, Any]:
    cfg = live_config("/tmp", radius_m=emu.radius_m)
    svc = LiveService(cfg, None).start()
    url = svc.url + "/"
    link = cfg.links[0].replace("udpin:", "udpout:")
    page_figures: dict[str, Any] = {}
    try:
        with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
            job = pool.submit(emulate, emu, link, warm_s + seconds + 1.0)
            if pages:
                from playwright.sync_api import sync_playwright

                with sync_playwright() as p:
                    browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
                    tabs = [
                        browser.new_page(viewport={"width": 1280, "height": 800})
                        for _ in range(pages)
                    ]
                    for tab in tabs:
                        tab.goto(url)
                    tabs[0].wait_for_function(
                        "document.getElementById('conn').textContent === 'live'", timeout=20_000
                    )
                    time.sleep(warm_s)
                    for tab in tabs:
                        tab.evaluate("window.dclConsole.perf.renderMs.length = 0")
                        tab.evaluate(PROBE)
                    start = len(svc.service.ticker.durations_s())
                    late0 = svc.service.ticker.late_ticks
                    time.sleep(seconds)
                    ticks = svc.service.ticker.durations_s()[start:]
                    late = svc.service.ticker.late_ticks - late0
                    render: list[float] = []
                    gaps: list[float] = []
                    for tab in tabs:
                        render += tab.evaluate("window.dclConsole.perf.renderMs.slice()")
                        gaps += tab.evaluate("window.__gaps.slice(1)")
                    robots = int(tabs[0].get_attribute("#map", "data-robots"))
                    browser.close()
                page_figures = {
                    "robots_drawn": robots,
                    "draw_ms_p50": q(render, 0.5),
                    "draw_ms_p99": q(render, 0.99),
                    "draw_ms_max": max(render) if render else None,
                    "frame_gap_ms_p50": q(gaps, 0.5),
                    "frame_gap_ms_p99": q(gaps, 0.99),
                    "frame_gap_ms_max": max(gaps) if gaps else None,
                }
            else:
                time.sleep(warm_s)
                start = len(svc.service.ticker.durations_s())
                late0 = svc.service.ticker.late_ticks
                time.sleep(seconds)
                ticks = svc.service.ticker.durations_s()[start:]
                late = svc.service.ticker.late_ticks - late0
            job.result()
    finally:
        svc.stop()
    ms = [t * 1e3 for t in ticks]
    return {
        "pages": pages,
        "ticks": len(ms),
        "tick_ms_p50": q(ms, 0.5),
        "tick_ms_p99": q(ms, 0.99),
        "late_ticks": late,
        "ws_clients_seen": pages,
        **page_figures,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=200)
    p.add_argument("--pages", type=int, default=5)
    p.add_argument("--seconds", type=float, default=15.0)
    p.add_argument("--warm", type=float, default=5.0, help="seconds before measuring")
    p.add_argument("--rounds", type=int, default=2, help="rounds of (no page, pages)")
    p.add_argument("--radius", type=float, default=0.15, help="sensing radius, m (1 m square)")
    a = p.parse_args()
    if not CHROMIUM.exists():
        sys.exit(f"{CHROMIUM} is missing (apt-get install -y chromium)")
    emu = EmulatorConfig(
        formation="random", robots=a.robots, radius_m=a.radius, noise_std_m=0.01, seed=0
    )
    rounds = []
    for _ in range(a.rounds):
        for pages in (0, a.pages):
            rounds.append(one_round(emu, pages, a.seconds, a.warm))
            print(json.dumps(rounds[-1]), file=sys.stderr, flush=True)
        rounds.append(one_streams_round(emu, a.pages, a.seconds, a.warm))
        print(json.dumps(rounds[-1]), file=sys.stderr, flush=True)
    headless = [r for r in rounds if r.get("headless_clients")]
    none = [r for r in rounds if r["pages"] == 0 and not r.get("headless_clients")]
    some = [r for r in rounds if r["pages"] > 0]
    p99_none = float(np.median([r["tick_ms_p99"] for r in none]))
    p99_some = float(np.median([r["tick_ms_p99"] for r in some]))
    out = {
        "robots": a.robots,
        "pages": a.pages,
        "seconds_per_round": a.seconds,
        "tick_ms_p99_no_page": p99_none,
        f"tick_ms_p99_{a.pages}_pages": p99_some,
        "tick_p99_ratio": p99_some / p99_none,
        f"tick_ms_p99_{a.pages}_headless_clients": float(
            np.median([r["tick_ms_p99"] for r in headless])
        ),
        "tick_p99_ratio_headless": float(np.median([r["tick_ms_p99"] for r in headless]))
        / p99_none,
        "draw_ms_p99": max(r["draw_ms_p99"] for r in some),
        "frame_gap_ms_p99": max(r["frame_gap_ms_p99"] for r in some),
        "rounds": rounds,
    }
    print(json.dumps(out, indent=1))
    res = ROOT / "benchmarks" / "results"
    res.mkdir(exist_ok=True)
    (res / "console.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
