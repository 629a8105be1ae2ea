"""Cost of the console page at 200 robots: the service's tick with pages open against no page,
measured in the same run (alternating rounds), and the page's own frame times.

The swarm (emulator) runs in its own process, as other machines would. The pages are tabs of
one headless Chromium (Debian's), driven by Playwright from a child process of its own: the
benchmark's process runs only the service (Playwright's client handles a message for every
CDP event it hears and would take the GIL from the service's threads). "Headless clients" are
a separate process that streams and polls as n pages do, without a browser (the service's
own cost).

On this 2-core machine the browser competes with the service for the same cores, which an
operator's laptop does not: so each configuration runs twice,
- unpinned: everything shares both cores (what this machine gives; a browser's CPU lands on
  the service's cores);
- pinned: the service (its engine thread and event loop) and the emulator on CPU 0, Chromium
  (every process and thread of it, with Playwright's driver) and the headless clients on CPU
  1 (`sched_setaffinity`; Chromium moves two threads of its browser process to CPU 0 itself,
  and they are moved back): the browser on another machine, as in real use.
Other jobs on the machine still share both cores, so rounds alternate and medians are kept.

Figures, per mode:
- tick p99 wall time (the ticker's, what `/health` reports), pages or clients vs none;
- engine CPU per tick (`time.thread_time` around `Session.tick`, publishing included): the
  work a tick does, apart from waiting for a core or the GIL; and the publishing part alone
  (the WebSocket message built and handed to the event loop, once per tick for all clients);
- the event loop thread's CPU per second (`/proc`): sending to clients, their polls;
- in the page: the time to draw a frame (map + charts, `S.perf.renderMs`, p50/p99/max) and the
  gaps between animation frames of a probe loop (p50/p99: what a user feels as jank), with 1
  page and with n pages; with `--probe sampled`, instead, the wait for a frame asked every
  100 ms (the 60 Hz loop is itself about 0.05 core a page of Chromium's frames).

- Chromium's CPU per second (its processes, from /proc), and the driver's (Playwright's node
  process and the child that runs it) apart.
It ends with a summary per mode against issue 16's targets: (a) tick p99 with n pages within
5% of no page, (b) the frame's p99 under 50 ms with n pages.

    .venv/bin/python benchmarks/bench_console.py [--robots 200] [--pages 5] [--seconds 10]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import threading
import time
import urllib.request
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager, suppress
from multiprocessing import get_context
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _service_run import emulate  # noqa: E402

from bridges.emulator import EmulatorConfig, EmulatorStats  # noqa: E402
from tests.e2e.browser import ARGS, CHROMIUM  # noqa: E402
from tests.e2e.conftest import LiveService, live_config  # noqa: E402

SERVICE_CPUS = {0}
CLIENT_CPUS = {1}
CLK_TCK = os.sysconf("SC_CLK_TCK")
PROBE = """(() => { const gaps = []; let last = performance.now();
  function f(t) { gaps.push(t - last); last = t; requestAnimationFrame(f); }
  requestAnimationFrame(f); window.__gaps = gaps; })()"""
# The 60 Hz probe above keeps Chromium making frames (about 0.05 core a page here): this one
# asks for a frame every 100 ms and keeps how long each took to come (--probe sampled).
SAMPLED = """(() => { const gaps = [0];
  setInterval(() => { const t0 = performance.now();
    requestAnimationFrame(() => gaps.push(performance.now() - t0)); }, 100);
  window.__gaps = gaps; })()"""


RESET = """(() => { const p = window.dclConsole.perf;
  for (const k of ["renderMs", "tickMs", "tableMs"]) p[k].length = 0; })()"""


def q(values: list[float], p: float) -> float | None:
    return float(np.quantile(np.asarray(values), p)) if values else None


def med(values: list[Any]) -> float | None:
    xs = [v for v in values if v is not None]
    return float(np.median(xs)) if xs else None


@contextmanager
def on_cpus(cpus: set[int]) -> Iterator[None]:
    """Run the calling thread (and what it starts: threads, processes) on `cpus`."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def thread_cpu_s(tid: int) -> float:
    """User + system CPU seconds of one thread of this process."""
    fields = Path(f"/proc/self/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def process_cpu_s(pids: list[int]) -> float:
    """User + system CPU seconds of the processes `pids` (those that still run)."""
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / CLK_TCK
    return total


def descendants(pid: int) -> list[int]:
    """Every process under `pid` (from /proc)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def emulate_on(cpus: set[int], emu: EmulatorConfig, link: str, seconds: float) -> EmulatorStats:
    os.sched_setaffinity(0, cpus)
    return emulate(emu, link, seconds)


POLLS = (("/api/v1/robots", 3.0), ("/api/v1/health", 3.0), ("/api/v1/metrics", 3.0),
         ("/api/v1/graph", 10.0), ("/api/v1/session", 5.0))  # fmt: skip


def stream_as_pages(cpus: set[int], base: str, n: int, seconds: float) -> int:
    """`n` clients that ask of the service what a console page does (the WebSocket stream
    and the page's polls), without a browser, for `seconds`; the messages received."""
    os.sched_setaffinity(0, cpus)
    import websockets

    received = 0

    async def main() -> None:
        stop = asyncio.get_running_loop().time() + seconds

        async def stream() -> None:
            nonlocal received
            url = base.replace("http", "ws") + "/api/v1/stream?format=columns"  # as the page
            async with websockets.connect(url, max_size=None) as ws:
                while asyncio.get_running_loop().time() < stop:
                    try:
                        await asyncio.wait_for(ws.recv(), 0.5)
                        received += 1
                    except TimeoutError:
                        pass

        async def poll(path: str, every_s: float) -> None:
            while asyncio.get_running_loop().time() < stop:
                await asyncio.to_thread(lambda: urllib.request.urlopen(base + path).read())
                await asyncio.sleep(every_s)

        jobs = [stream() for _ in range(n)]
        jobs += [poll(path, every) for _ in range(n) for path, every in POLLS]
        await asyncio.gather(*jobs)

    asyncio.run(main())
    return received


class TickProbe:
    """Engine CPU of each tick (on the engine thread, from the engine's `run_tick` to the
    last of the session's subscribers: the tick and its publishing, as `Session.tick` runs
    them; the driver holds `Session.tick` itself bound), the event loop's CPU to build and
    encode each WebSocket message (`Publisher._send`), and each message's size (pages and
    headless clients read the lean form, `?format=columns`). The test harness's own tick
    listener (which decodes every message) is removed: without a page the service builds no
    message, as in production."""

    def __init__(self, svc: LiveService) -> None:
        self.tick_cpu_ms: list[float] = []
        self.build_cpu_ms: list[float] = []
        self.message_bytes: list[int] = []
        self.on = False
        service = svc.service
        session, publisher, hub = service.session, service.publisher, service.hub
        assert publisher is not None
        publisher.on_tick.clear()
        engine = session.engine
        run_tick, send, publish = engine.run_tick, publisher._send, hub.publish
        started = [0.0]

        def timed_tick(*a: Any, **kw: Any) -> Any:
            started[0] = time.thread_time()
            return run_tick(*a, **kw)

        def ticked(est: Any, score: Any) -> None:  # the session's last subscriber
            if self.on:
                self.tick_cpu_ms.append((time.thread_time() - started[0]) * 1e3)

        def timed_send(*a: Any) -> None:
            c0 = time.thread_time()
            send(*a)
            if self.on:
                self.build_cpu_ms.append((time.thread_time() - c0) * 1e3)

        def sized(text: str, format: str = "tick") -> None:
            if self.on:
                self.message_bytes.append(len(text))
            publish(text, format)

        engine.run_tick = timed_tick  # type: ignore[method-assign]
        session.subscribers.append(ticked)
        publisher._send = timed_send  # type: ignore[method-assign,assignment]
        hub.publish = sized  # type: ignore[method-assign]


def engine_tid() -> int:
    for t in threading.enumerate():
        if t.name == "dcl-engine" and t.native_id is not None:
            return t.native_id
    raise RuntimeError("no engine thread")


def measure(svc: LiveService, probe: TickProbe, seconds: float) -> dict[str, Any]:
    """Tick figures over the next `seconds` (the caller's clients keep running)."""
    ticker = svc.service.ticker
    loop_tid, eng_tid = svc._thread.native_id, engine_tid()
    assert loop_tid is not None
    start, late0 = len(ticker.durations_s()), ticker.late_ticks
    ranges0 = svc.service.session.counters.ranges
    cpu0 = thread_cpu_s(loop_tid), thread_cpu_s(eng_tid)
    t0 = time.perf_counter()
    probe.on = True
    time.sleep(seconds)
    probe.on = False
    wall = time.perf_counter() - t0
    ms = [t * 1e3 for t in ticker.durations_s()[start:]]
    return {
        "ticks": len(ms),
        "tick_ms_p50": q(ms, 0.5),
        "tick_ms_p99": q(ms, 0.99),
        "late_ticks": ticker.late_ticks - late0,
        "tick_cpu_ms_p50": q(probe.tick_cpu_ms, 0.5),
        "tick_cpu_ms_p99": q(probe.tick_cpu_ms, 0.99),
        "build_cpu_ms_p50": q(probe.build_cpu_ms, 0.5),
        "build_cpu_ms_p99": q(probe.build_cpu_ms, 0.99),
        "message_kb": q([b / 1e3 for b in probe.message_bytes], 0.5),
        "engine_cpu_per_s": (thread_cpu_s(eng_tid) - cpu0[1]) / wall,
        "loop_cpu_per_s": (thread_cpu_s(loop_tid) - cpu0[0]) / wall,
        "ranges_per_s": (svc.service.session.counters.ranges - ranges0) / wall,
        "ws_dropped": sum(s.dropped for s in svc.service.hub.subscribers),
    }


def comm(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        return ""


def drive_pages(conn: Connection, url: str, n: int, cpus: set[int], frames_probe: str) -> None:
    """In a child process (on `cpus`, as are Chromium and Playwright's driver, which inherit
    it): open `n` tabs of one headless Chromium on `url`; on "start", reset the pages' figures
    and start the frame probe; on "stop", send the pages' figures and the CPU per second of
    Chromium's processes and of the driver (Playwright's node process and this one) meanwhile.
    The service's process then runs none of the browser's traffic (Playwright's client takes
    the GIL for every CDP message it handles)."""
    os.sched_setaffinity(0, cpus)
    try:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            try:
                tabs = [browser.new_page(viewport={"width": 1280, "height": 800}) for _ in range(n)]
                for tab in tabs:
                    tab.goto(url)
                for tab in tabs:
                    tab.wait_for_function(
                        "document.getElementById('conn').textContent === 'live'", timeout=30_000
                    )
                conn.send({"ready": True})
                conn.recv()  # start
                for tab in tabs:
                    tab.evaluate(RESET)
                    tab.evaluate(SAMPLED if frames_probe == "sampled" else PROBE)
                procs = descendants(os.getpid())
                ours = [pid for pid in procs if "chrom" in comm(pid)]
                # Chromium moves a few of its browser process's threads to CPU 0 itself
                # ("Thread<00>", "Thread<01>"): back to `cpus` with the rest
                repinned = pin_threads(procs, cpus)
                driver = [os.getpid()] + [pid for pid in procs if pid not in set(ours)]
                c0, d0, t0 = process_cpu_s(ours), process_cpu_s(driver), time.perf_counter()
                conn.send({"started": True})
                conn.recv()  # stop
                wall = time.perf_counter() - t0
                out = {
                    "browser_cpu_per_s": (process_cpu_s(ours) - c0) / wall,
                    "driver_cpu_per_s": (process_cpu_s(driver) - d0) / wall,
                    "browser_processes": len(ours),
                    "browser_on_cpus": sorted(cpus),
                    "browser_threads_repinned": repinned,
                    "browser_threads_off_cpus": threads_off(ours, cpus),
                }
                conn.send(out | page_figures(tabs))
            finally:
                browser.close()
    except BaseException as e:  # the parent reports it
        conn.send({"error": f"{type(e).__name__}: {e}"})


def pin_threads(pids: list[int], cpus: set[int]) -> int:
    """Pin every thread of `pids` to `cpus`; how many were allowed elsewhere before."""
    moved = 0
    for pid in pids:
        for task in Path(f"/proc/{pid}/task").glob("*"):
            with suppress(OSError, ValueError):  # the thread ended meanwhile
                tid = int(task.name)
                if not os.sched_getaffinity(tid) <= cpus:
                    os.sched_setaffinity(tid, cpus)
                    moved += 1
    return moved


def threads_off(pids: list[int], cpus: set[int]) -> int:
    """Threads of `pids` allowed to run anywhere but `cpus` (0 when all are pinned there)."""
    off = 0
    for pid in pids:
        for task in Path(f"/proc/{pid}/task").glob("*"):
            with suppress(OSError, ValueError):  # the thread ended meanwhile
                off += not os.sched_getaffinity(int(task.name)) <= cpus
    return off


def answer(conn: Connection, timeout_s: float) -> dict[str, Any]:
    if not conn.poll(timeout_s):
        raise RuntimeError(f"the browser process did not answer within {timeout_s} s")
    got: dict[str, Any] = conn.recv()
    if "error" in got:
        raise RuntimeError("the browser process: " + got["error"])
    return got


def page_figures(tabs: list[Any]) -> dict[str, Any]:
    render: list[float] = []
    gaps: list[float] = []
    message: list[float] = []
    table: list[float] = []
    for tab in tabs:
        render += tab.evaluate("window.dclConsole.perf.renderMs.slice()")
        message += tab.evaluate("window.dclConsole.perf.tickMs.slice()")
        table += tab.evaluate("window.dclConsole.perf.tableMs.slice()")
        gaps += tab.evaluate("window.__gaps.slice(1)")
    return {
        "robots_drawn": int(tabs[0].get_attribute("#map", "data-robots")),
        "trails_drawn": int(tabs[0].get_attribute("#map", "data-trails") or 0),
        "rows_in_table": int(
            tabs[0].evaluate("document.querySelectorAll('#vehicles tbody tr').length")
        ),
        "frames_drawn": len(render),
        "draw_ms_p50": q(render, 0.5),
        "draw_ms_p99": q(render, 0.99),
        "draw_ms_max": max(render) if render else None,
        "message_ms_p99": q(message, 0.99),
        "table_ms_p99": q(table, 0.99),
        "visible_tabs": sum(t.evaluate("document.visibilityState") == "visible" for t in tabs),
        "frame_gap_ms_p50": q(gaps, 0.5),
        "frame_gap_ms_p99": q(gaps, 0.99),
        "frame_gap_ms_max": max(gaps) if gaps else None,
    }


def steady(svc: LiveService, timeout_s: float = 60.0) -> None:
    """Wait until the swarm's ranges arrive at a steady rate (its process takes a while)."""
    counters = svc.service.session.counters
    deadline = time.monotonic() + timeout_s
    last = -1.0
    while time.monotonic() < deadline:
        n0 = counters.ranges
        time.sleep(1.0)
        rate = counters.ranges - n0
        if rate > 0 and abs(rate - last) < 0.1 * rate:
            return
        last = rate


def one_round(
    emu: EmulatorConfig,
    kind: str,
    n: int,
    pinned: bool,
    seconds: float,
    warm_s: float,
    frames_probe: str = "60hz",
) -> dict[str, Any]:
    """kind: "none", "pages" (n Chromium tabs) or "headless" (n clients without a browser)."""
    service_cpus = SERVICE_CPUS if pinned else os.sched_getaffinity(0)
    client_cpus = CLIENT_CPUS if pinned else os.sched_getaffinity(0)
    cfg = live_config("/tmp", radius_m=emu.radius_m)
    link = cfg.links[0].replace("udpin:", "udpout:")
    with on_cpus(service_cpus):
        svc = LiveService(cfg, None).start()
    probe = TickProbe(svc)
    run_s = warm_s + seconds + 1.0  # headless clients
    out: dict[str, Any] = {"mode": "pinned" if pinned else "unpinned", "kind": kind, "n": n}
    out["load_average"] = os.getloadavg()[0]
    if kind == "pages":
        out["probe"] = frames_probe
    ctx = get_context("spawn")
    # the swarm runs until the round ends (a browser's start takes a while)
    swarm = ctx.Process(target=emulate_on, args=(service_cpus, emu, link, 3600.0), daemon=True)
    swarm.start()
    try:
        steady(svc)
        with ProcessPoolExecutor(1, mp_context=ctx) as pool:
            clients: Future[int] | None = None
            if kind == "headless":
                clients = pool.submit(stream_as_pages, client_cpus, svc.url, n, run_s)
            if kind == "pages":
                here, there = ctx.Pipe()
                args = (there, svc.url + "/", n, client_cpus, frames_probe)
                driver = ctx.Process(target=drive_pages, args=args, daemon=True)
                driver.start()
                try:
                    answer(here, 300.0)  # the tabs stream (slow on a loaded machine)
                    time.sleep(warm_s)
                    here.send("start")
                    answer(here, 120.0)
                    out |= measure(svc, probe, seconds)
                    here.send("stop")
                    out |= answer(here, 300.0)  # five tabs on a starved core answer slowly
                finally:
                    driver.join(30)
                    if driver.is_alive():
                        driver.terminate()
            else:
                time.sleep(warm_s)
                out |= measure(svc, probe, seconds)
            if clients is not None:
                out["messages_received"] = clients.result()
    finally:
        swarm.terminate()
        swarm.join(10)
        svc.stop()
    return out


STARVED = 0.5  # a round whose swarm sent less than this of the best round's ranges


def summary(rounds: list[dict[str, Any]], mode: str, pages: int) -> dict[str, Any]:
    """Medians over the rounds of `mode` whose swarm was not starved of CPU (fewer ranges
    make cheaper ticks: such a round does not compare)."""
    best = max(r["ranges_per_s"] for r in rounds)
    kept = [r for r in rounds if r["mode"] == mode and r["ranges_per_s"] >= STARVED * best]

    def of(kind: str, n: int, key: str) -> float | None:
        return med([r.get(key) for r in kept if r["kind"] == kind and r["n"] == n])

    def ratio(a: float | None, b: float | None) -> float | None:
        return None if a is None or not b else a / b

    out: dict[str, Any] = {
        "rounds_kept": len(kept),
        "rounds_starved": sum(r["mode"] == mode for r in rounds) - len(kept),
    }
    for key in ("tick_ms_p99", "tick_cpu_ms_p99"):
        none = of("none", 0, key)
        out[f"{key}_no_page"] = none
        for kind, n in (("pages", pages), ("pages", 1), ("headless", pages)):
            label = f"{n}_{'pages' if kind == 'pages' else 'headless_clients'}"
            out[f"{key}_{label}"] = of(kind, n, key)
            out[f"{key}_ratio_{label}"] = ratio(of(kind, n, key), none)
    out["build_cpu_ms_p50"] = of("pages", pages, "build_cpu_ms_p50")
    out["message_kb"] = of("pages", pages, "message_kb")
    out["loop_cpu_per_s_no_page"] = of("none", 0, "loop_cpu_per_s")
    out[f"loop_cpu_per_s_{pages}_pages"] = of("pages", pages, "loop_cpu_per_s")
    out[f"ws_dropped_{pages}_pages"] = of("pages", pages, "ws_dropped")
    out["ranges_per_s_no_page"] = of("none", 0, "ranges_per_s")
    out[f"ranges_per_s_{pages}_pages"] = of("pages", pages, "ranges_per_s")
    for n in (1, pages):
        out[f"browser_cpu_per_s_{n}_pages"] = of("pages", n, "browser_cpu_per_s")
        out[f"driver_cpu_per_s_{n}_pages"] = of("pages", n, "driver_cpu_per_s")
    for n in (1, pages):
        for key in ("draw_ms_p50", "draw_ms_p99", "frame_gap_ms_p50", "frame_gap_ms_p99"):
            out[f"{key}_{n}_pages"] = of("pages", n, key)
    return out


TICK_TARGET = 1.05  # the service's tick p99 with the pages open, against no page
FRAME_TARGET_MS = 50.0  # the page's frame (one animation frame's script) p99


def verdict(m: dict[str, Any], mode: str, pages: int, rounds: list[dict[str, Any]]) -> str:
    """The summary of one mode against issue 16's targets, in words."""

    def f(v: float | None, unit: str = "", d: int = 1) -> str:
        return "-" if v is None else f"{v:.{d}f}{unit}"

    loads = [r["load_average"] for r in rounds if r["mode"] == mode]
    r_wall, r_cpu = m[f"tick_ms_p99_ratio_{pages}_pages"], m[f"tick_cpu_ms_p99_ratio_{pages}_pages"]
    draw = m[f"draw_ms_p99_{pages}_pages"]
    met = lambda ok: "met" if ok else "NOT met"  # noqa: E731
    return "\n".join(
        [
            f"== {mode}: {m['rounds_kept']} rounds kept, {m['rounds_starved']} left out (swarm "
            f"starved); load average {min(loads, default=0):.1f}-{max(loads, default=0):.1f}",
            f"  swarm ranges/s: no page {f(m['ranges_per_s_no_page'], '', 0)}, {pages} pages "
            f"{f(m[f'ranges_per_s_{pages}_pages'], '', 0)}",
            f"  (a) tick p99 wall: no page {f(m['tick_ms_p99_no_page'], ' ms')}, {pages} pages "
            f"{f(m[f'tick_ms_p99_{pages}_pages'], ' ms')} ({f(r_wall, 'x', 2)}; target <= "
            f"{TICK_TARGET}x: {met(r_wall is not None and r_wall <= TICK_TARGET)}); engine CPU per "
            f"tick p99 {f(m['tick_cpu_ms_p99_no_page'], ' ms')} vs "
            f"{f(m[f'tick_cpu_ms_p99_{pages}_pages'], ' ms')} ({f(r_cpu, 'x', 2)})",
            f"  (b) frame p99, {pages} pages: {f(draw, ' ms')} (target < {FRAME_TARGET_MS:.0f} ms: "
            f"{met(draw is not None and draw < FRAME_TARGET_MS)}); 1 page "
            f"{f(m['draw_ms_p99_1_pages'], ' ms')}; frame gap p99 {pages} pages "
            f"{f(m[f'frame_gap_ms_p99_{pages}_pages'], ' ms', 0)}",
            f"  Chromium CPU: 1 page {f(m['browser_cpu_per_s_1_pages'], ' core', 2)}, {pages} pages "
            f"{f(m[f'browser_cpu_per_s_{pages}_pages'], ' core', 2)}; Playwright's driver "
            f"{f(m[f'driver_cpu_per_s_{pages}_pages'], ' core', 2)} (not the service's process)",
        ]
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=200)
    p.add_argument("--pages", type=int, default=5)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--warm", type=float, default=4.0, help="seconds before measuring")
    p.add_argument("--rounds", type=int, default=2, help="rounds of every configuration")
    p.add_argument("--radius", type=float, default=0.15, help="sensing radius, m (1 m square)")
    p.add_argument("--modes", default="unpinned,pinned")
    p.add_argument("--kinds", default="none,pages,headless,page", help="page: one page")
    p.add_argument(
        "--probe",
        choices=("60hz", "sampled"),
        default="60hz",
        help="frame gaps of a 60 Hz requestAnimationFrame loop, or the wait for a frame asked "
        "every 100 ms (the page's frames without the probe's own)",
    )
    a = p.parse_args()
    if not CHROMIUM.exists():
        sys.exit(f"{CHROMIUM} is missing (apt-get install -y chromium)")
    if not {0, 1} <= os.sched_getaffinity(0):
        sys.exit("needs CPUs 0 and 1")
    emu = EmulatorConfig(
        formation="random", robots=a.robots, radius_m=a.radius, noise_std_m=0.01, seed=0
    )
    modes = a.modes.split(",")
    every = {"none": ("none", 0), "pages": ("pages", a.pages), "headless": ("headless", a.pages),
             "page": ("pages", 1)}  # fmt: skip
    configs = [every[k] for k in a.kinds.split(",")]
    rounds = []
    for _ in range(a.rounds):
        for mode in modes:
            for kind, n in configs:
                pinned = mode == "pinned"
                rounds.append(one_round(emu, kind, n, pinned, a.seconds, a.warm, a.probe))
                print(json.dumps(rounds[-1]), file=sys.stderr, flush=True)
    out = {
        "load_average": [r["load_average"] for r in rounds],
        "robots": a.robots,
        "pages": a.pages,
        "seconds_per_round": a.seconds,
        **{mode: summary(rounds, mode, a.pages) for mode in modes},
        "rounds": rounds,
    }
    print(json.dumps(out, indent=1))
    for mode in modes:
        print(verdict(out[mode], mode, a.pages, rounds))
    res = ROOT / "benchmarks" / "results"
    res.mkdir(exist_ok=True)
    (res / "console.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
