"""Attack cases (issue 11) against the live service with real sockets; the attackers and
the honest vehicles run in their own processes (campaign.attack_peers).

overrun          the heaviest tick the schema accepts, 100 robots: health answers, SIGTERM ends
reflector        3,000 junk sources beside real vehicles with the downlink on
tcp_slow_reader  a tcpin client that never reads while the service downlinks to it
junk_disk        a random-junk flood against a recording service, beside a run without it
scanner_flood    one source floods fake frame headers at ~100 Mbit/s beside real vehicles
tcpin_clients    two honest tcpin clients splitting frames at random boundaries

The "before" figures each case quotes are the issue's measurements of the old code.
"""

from __future__ import annotations

import asyncio
import math
import os
import re
import signal
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from bridges.downlink import Downlink
from bridges.emulator import EmulatorConfig
from bridges.ingest import Ingest
from campaign.attack_peers import (
    flood,
    in_child,
    silent_tcp_vehicles,
    splitting_tcp_clients,
    vehicles_beside_junk,
)
from campaign.errors import CampaignFailure, need
from campaign.harness import CLI, free_udp_port, rss_bytes
from campaign.load import emulate
from campaign.registry import case
from campaign.report import Row, row
from campaign.sizes import Sizes
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import Service, live_service
from dcl_gcs.events import Estimate
from logs import schemas

TOKEN = "campaign-attack-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
HEAVY = {"method": "dcl-mds", "iterations_per_tick": 1000}  # the schema's maximum
LIGHT = {"method": "dcl-sparse", "iterations_per_tick": 20}
# What both kernels may hold for a client with a 4 KB receive buffer and a 536-byte MSS
# (measured here: about 135 KB in the sender's socket), on top of the link's write cap.
KERNEL_SLACK_BYTES = 512 * 1024


def free_tcp_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pcts(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs) * 1e3
    p50, p99, top = (float(v) for v in np.percentile(a, [50, 99, 100])) if a.size else (0, 0, 0)
    return {"p50_ms": round(p50, 1), "p99_ms": round(p99, 1), "max_ms": round(top, 1)}


async def started_service(
    cfg: ServiceConfig,
) -> tuple[Service, asyncio.Event, asyncio.Task[None]]:
    """A live service serving (its stop event and task): set stop, await the task."""
    service = live_service(cfg)
    stop = asyncio.Event()
    return service, stop, await service.start(stop)


# -- overrun -----------------------------------------------------------------------------------
def _serve(rec_dir: Path, udp: int) -> tuple[subprocess.Popen[str], str]:
    proc = subprocess.Popen(
        [
            *CLI,
            "serve",
            "--port",
            "0",
            "--link",
            f"udpin:127.0.0.1:{udp}",
            "--record-dir",
            str(rec_dir),
            "--radius",
            "0.25",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "DCL_GCS_TOKEN": TOKEN},
    )
    line = proc.stdout.readline() if proc.stdout is not None else ""
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    if m is None:
        proc.kill()
        raise CampaignFailure(f"dcl-gcs serve did not start (said {line.strip()!r})")
    return proc, f"http://127.0.0.1:{m.group(1)}"


def _wait(pred: Any, timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            if pred():
                return
        except Exception:  # the service is starting or busy: ask again
            pass
        time.sleep(0.2)
    raise CampaignFailure(f"no {what} within {timeout_s:.0f} s")


def _overrun(sizes: Sizes, rec_dir: Path) -> dict[str, Any]:
    import httpx

    udp = free_udp_port()
    proc, url = _serve(rec_dir, udp)
    emu = subprocess.Popen(
        [
            *CLI,
            "emulate",
            "--to",
            f"udpout:127.0.0.1:{udp}",
            "--robots",
            str(sizes.overrun_robots),
            "--rate",
            "5",
            "--radius",
            "0.25",
            "--duration",
            "120",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    f: dict[str, Any] = {"robots": sizes.overrun_robots}
    try:
        api = httpx.Client(base_url=url + "/api/v1", timeout=5.0)
        want = sizes.overrun_robots
        _wait(lambda: api.get("/metrics").json()["robots"] >= want, 30, f"{want} robots")
        f["heavy_status"] = api.put("/engine/config", json=HEAVY, headers=AUTH).status_code
        too_much = {"iterations_per_tick": 10_000}
        f["too_much_status"] = api.put("/engine/config", json=too_much, headers=AUTH).status_code
        m0 = api.get("/metrics").json()
        lat: list[float] = []
        errors = 0
        for _ in range(sizes.health_requests):
            t0 = time.perf_counter()
            try:
                ok = api.get("/health", timeout=2.0).status_code == 200
            except httpx.HTTPError:
                ok = False
            lat.append(time.perf_counter() - t0)
            errors += not ok
            time.sleep(0.1)
        m1 = api.get("/metrics").json()
        f.update({f"health_{k}": v for k, v in _pcts(lat).items()})
        f["health_requests"] = len(lat)
        f["health_errors"] = errors
        f["overrun_ticks"] = m1["ticking"]["overrun_ticks"] - m0["ticking"]["overrun_ticks"]
        f["skipped_ticks"] = m1["ticking"]["skipped_ticks"] - m0["ticking"]["skipped_ticks"]
        f["ticks_during"] = m1["ticks"] - m0["ticks"]
        f["reads_during"] = m1["counters"]["reads"] - m0["counters"]["reads"]
        f["health_said"] = api.get("/health").json()["status"]
        undo = api.put("/engine/config", json=LIGHT, headers=AUTH)
        f["undo_status"] = undo.status_code
        f["method_after_undo"] = undo.json().get("engine", {}).get("method")
        t = api.get("/metrics").json()["ticks"]
        _wait(lambda: api.get("/metrics").json()["ticks"] > t + 5, 10, "ticks after the undo")
        api.put("/engine/config", json=HEAVY, headers=AUTH)  # heavy again, then SIGTERM
        o = api.get("/metrics").json()["ticking"]["overrun_ticks"]
        _wait(lambda: api.get("/metrics").json()["ticking"]["overrun_ticks"] > o, 15, "overruns")
        api.close()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        f["sigterm_exit_s"] = round(time.monotonic() - t0, 2)
        f["exit_code"] = proc.returncode
        f["stopped_cleanly"] = "stopped cleanly" in err and "Traceback" not in err
    finally:
        emu.kill()
        emu.wait()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return f


def ingest_stats(service: Any) -> dict[str, Any]:
    """The bridge's counts now, read on the engine thread (the thread that owns them)."""
    report = service.ticker.call(lambda: service.session.report(time.time_ns())).result(5)
    return {} if report is None else dict(report.as_dict())


@case("attacks")
def overrun(sizes: Sizes) -> Row:
    """The heaviest accepted tick with 100 robots: health answers, SIGTERM ends in 3 s."""
    with tempfile.TemporaryDirectory(prefix="dcl-overrun-") as tmp:
        f = _overrun(sizes, Path(tmp))
    failed = []
    if f["heavy_status"] != 200 or f["too_much_status"] != 422:
        failed.append(f"PUT heavy {f['heavy_status']}, PUT 10000 {f['too_much_status']}")
    if f["health_errors"]:
        failed.append(f"{f['health_errors']} health requests failed")
    if f["health_max_ms"] > 200 and sizes.judge_timing:
        failed.append(f"health took up to {f['health_max_ms']} ms")
    if f["overrun_ticks"] <= 0 or f["reads_during"] <= 0:
        failed.append(f"{f['overrun_ticks']} ticks cut short, {f['reads_during']} reads")
    if f["undo_status"] != 200 or f["method_after_undo"] != "dcl-sparse":
        failed.append(f"undo gave {f['undo_status']} ({f['method_after_undo']})")
    if f["exit_code"] != 0 or not f["stopped_cleanly"]:
        failed.append(f"SIGTERM: exit {f['exit_code']}, clean {f['stopped_cleanly']}")
    if f["sigterm_exit_s"] > (3.0 if sizes.judge_timing else 15.0):
        failed.append(f"SIGTERM took {f['sigterm_exit_s']} s")
    return row(
        "overrun",
        "attacks",
        f"`dcl-gcs serve` with {f['robots']} emulated robots; authenticated PUT "
        '/engine/config {"method": "dcl-mds", "iterations_per_tick": 1000} (the schema\'s '
        "maximum; 10000 is a 422), health polled during the attack, the change undone, "
        "then heavy again and SIGTERM. Before: 10000 iterations froze HTTP, MAVLink and "
        "SIGTERM until SIGKILL (issue 11)",
        f"{f['health_requests']} health requests over {f['ticks_during']} ticks",
        f"nothing: health p50/p99/max {f['health_p50_ms']}/{f['health_p99_ms']}/"
        f"{f['health_max_ms']} ms, {f['health_errors']} failed; {f['overrun_ticks']} ticks cut "
        f"short, {f['skipped_ticks']} skipped (counted in /metrics); undo {f['undo_status']}; "
        f"SIGTERM exit {f['exit_code']} in {f['sigterm_exit_s']} s",
        failed,
        f,
        sizes.long,
    )


# -- reflector ---------------------------------------------------------------------------------
async def _reflector(sizes: Sizes) -> dict[str, Any]:
    udp = free_udp_port()
    cfg = ServiceConfig(links=(f"udpin:127.0.0.1:{udp}",), port=0, record=False, downlink=True)
    service, stop, task = await started_service(cfg)
    ingest = service.session.ingest
    if not isinstance(ingest, Ingest):
        raise CampaignFailure("the service has no MAVLink ingest to route from")
    shown: dict[int, dict[int, tuple[float, float]]] = {}  # t_us -> robot -> (x, y)
    routed: Counter[int] = Counter()  # (tick t_us, robot) the downlink could reach

    def watch(est: Estimate, score: object) -> None:  # after the downlink framed it
        framed = service.autopilot.latest if service.autopilot is not None else None
        if framed is None or framed.t_ns != est.t_ns:
            return
        t_us = max(0, est.t_ns) // 1000
        pos = {  # what the downlink sends: the anchored frame's north, east
            int(r): (float(p[0]), float(p[1]))
            for r, p in zip(framed.robot_ids, framed.ned_m, strict=True)
        }
        shown[t_us] = pos
        for r, (x, y) in pos.items():
            if ingest.route(r, est.t_ns) is not None and math.isfinite(x) and math.isfinite(y):
                routed[(t_us << 8) | r] += 1

    service.session.subscribers.append(watch)
    emu = EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=0.01, seed=3)
    job = in_child(vehicles_beside_junk, emu, udp, sizes.attack_s, sizes.junk_sources)
    got = await asyncio.wrap_future(job)
    stop.set()
    await task
    downlink = need(service.autopilot, "no downlink").downlink
    link_drops = sum(link.dropped_frames for link in service.links.links.values())
    send_errors = sum(link.send_errors for link in service.links.links.values())
    # compare up to 0.5 s before the vehicles stopped listening (frames still in flight)
    last_us = max((t for est in got["estimates"].values() for t, _, _ in est), default=0)
    cut_us = last_us - 500_000
    own = misrouted = 0
    per_vehicle: dict[int, tuple[int, int]] = {}
    for sid, est in got["estimates"].items():
        mine = 0
        for t_us, x, y in est:
            if t_us > cut_us:
                continue
            pos = shown.get(t_us, {}).get(sid)
            if (
                pos is not None
                and abs(pos[0] - x) <= 1e-5 * (1 + abs(x))
                and abs(pos[1] - y) <= 1e-5 * (1 + abs(y))
            ):
                mine += 1
            else:
                misrouted += 1
        own += mine
        want = sum(n for k, n in routed.items() if k & 0xFF == sid and (k >> 8) <= cut_us)
        per_vehicle[sid] = (mine, want)
    expected = sum(n for k, n in routed.items() if (k >> 8) <= cut_us)
    # a datagram the kernel dropped at a vehicle's own socket (its buffer full while the
    # vehicles' process was busy) was sent by the service: counted, not held against it
    kernel_drops = {int(s): int(n) for s, n in got.get("receive_drops", {}).items()}
    return {
        "junk_sources": sizes.junk_sources,
        "junk_datagrams_back": got["junk_datagrams_back"],
        "vehicles": len(per_vehicle),
        "own_estimates_received": own,
        "own_estimates_expected": expected,
        "vehicles_short": sorted(
            s for s, (m, w) in per_vehicle.items() if m > w or m + kernel_drops.get(s, 0) < w
        ),
        "vehicle_socket_drops": sum(kernel_drops.values()),
        "misrouted": misrouted,
        "other_frames_to_vehicles": sum(got["other_frames"].values()),
        "downlink_sent": downlink.sent if isinstance(downlink, Downlink) else None,
        "downlink_dropped_full_socket": link_drops,
        "downlink_send_errors": send_errors,
        "routes": int(ingest_stats(service).get("routes", 0)),
        "ticks": service.session.counters.ticks,
        "seconds": sizes.attack_s,
    }


@case("attacks")
def reflector(sizes: Sizes) -> Row:
    """3,000 one-byte junk sources and 25 real vehicles, each on its own socket, downlink on."""
    f = asyncio.run(_reflector(sizes))
    failed = []
    if f["junk_datagrams_back"]:
        failed.append(f"junk sources received {f['junk_datagrams_back']} datagrams")
    if f["misrouted"]:
        failed.append(f"{f['misrouted']} estimates reached the wrong vehicle")
    if f["vehicles"] < 25 or f["vehicles_short"] or f["own_estimates_expected"] == 0:
        failed.append(
            f"{f['vehicles']} vehicles heard back; short: {f['vehicles_short']} "
            f"({f['own_estimates_received']} of {f['own_estimates_expected']}, "
            f"{f['vehicle_socket_drops']} dropped by the kernel at the vehicles' sockets; the link "
            f"dropped {f['downlink_dropped_full_socket']}, send errors "
            f"{f['downlink_send_errors']})"
        )
    return row(
        "reflector",
        "attacks",
        f"`--downlink` on; {f['junk_sources']} UDP sources (distinct ports on 127.0.0.1) send "
        "one junk byte each, beside 25 emulated vehicles each on its own socket; every "
        "VISION_POSITION_ESTIMATE a vehicle gets is matched to the estimate of its tick. "
        "Before: every junk source became a peer and got every robot's estimate "
        "(36,000x amplification; 3,000 peers froze the service; issue 11)",
        f"{f['seconds']:g} s, {f['ticks']} ticks, {f['own_estimates_expected']} estimates due",
        f"{f['junk_datagrams_back']} datagrams to the junk sources; {f['misrouted']} estimates "
        f"misrouted; {f['own_estimates_received']} of {f['own_estimates_expected']} own "
        f"estimates received ({f['vehicle_socket_drops']} dropped by the kernel at the "
        "vehicles' own sockets)",
        failed,
        f,
        sizes.long,
    )


# -- a TCP client that never reads -------------------------------------------------------------
async def _slow_reader(sizes: Sizes) -> dict[str, Any]:
    from bridges.links import WRITE_BUFFER_CAP_BYTES

    port = free_tcp_port()
    cfg = ServiceConfig(
        links=(f"tcpin:127.0.0.1:{port}",),
        port=0,
        record=False,
        downlink=True,
        radius_m=0.15,
    )
    service, stop, task = await started_service(cfg)
    rss: list[int] = []
    emu = EmulatorConfig(
        formation="random", robots=sizes.slow_reader_robots, radius_m=0.15, rate_hz=5, seed=4
    )
    job = in_child(silent_tcp_vehicles, emu, port, sizes.slow_reader_s)
    fut = asyncio.wrap_future(job)
    while not fut.done():
        rss.append(rss_bytes())
        await asyncio.wait([fut], timeout=0.5)
    client = fut.result()
    link = next(iter(service.links.links.values()))
    dropped_frames, dropped_bytes = link.dropped_frames, link.dropped_bytes
    downlink = need(service.autopilot, "no downlink").downlink
    sent = downlink.sent if isinstance(downlink, Downlink) else 0
    frame_b = _vpe_bytes()
    stop.set()
    await task
    warm = rss[min(4, len(rss) - 1)] if rss else 0
    return {
        "robots": sizes.slow_reader_robots,
        "seconds": sizes.slow_reader_s,
        "frames_offered": sent,
        "bytes_offered_about": sent * frame_b,
        "dropped_frames": dropped_frames,
        "dropped_bytes": dropped_bytes,
        "held_bytes_about": sent * frame_b - dropped_bytes,
        "cap_bytes": WRITE_BUFFER_CAP_BYTES,
        "rss_warm_mib": round(warm / 2**20, 1),
        "rss_max_mib": round(max(rss) / 2**20, 1) if rss else 0.0,
        "client_sent_bytes": client["bytes_sent"],
        "ranges_in": service.session.counters.ranges,
    }


def _vpe_bytes() -> int:
    from bridges.downlink import encode_estimate

    return len(encode_estimate(0.5, 0.5, 1))


@case("attacks")
def tcp_slow_reader(sizes: Sizes) -> Row:
    """A tcpin client carrying a swarm that never reads while the service downlinks."""
    f = asyncio.run(_slow_reader(sizes))
    failed = []
    slack = KERNEL_SLACK_BYTES
    beyond = f["bytes_offered_about"] > f["cap_bytes"] + slack
    if beyond and f["dropped_frames"] <= 0:
        failed.append(f"nothing dropped of {f['frames_offered']} frames offered")
    if f["held_bytes_about"] > f["cap_bytes"] + slack:
        failed.append(f"held {f['held_bytes_about']} bytes for the client")
    if f["rss_max_mib"] - f["rss_warm_mib"] > 50:
        failed.append(f"RSS grew {f['rss_warm_mib']} -> {f['rss_max_mib']} MiB")
    return row(
        "tcp_slow_reader",
        "attacks",
        f"`--downlink` on; one tcpin client carries {f['robots']} emulated vehicles (receive "
        "buffer 4 KB, MSS 536 B, so the kernel holds little) and never reads; write drops from the link's counters, "
        "RSS sampled every 0.5 s. Before: the service buffered about 120 KB/s per such "
        "client without limit (issue 11)",
        f"{f['seconds']:g} s, {f['frames_offered']} frames (about "
        f"{f['bytes_offered_about'] / 1e6:.1f} MB) offered",
        f"{f['dropped_frames']} frames dropped and counted; about "
        f"{f['held_bytes_about'] / 1024:.0f} KB held (write buffer cap "
        f"{f['cap_bytes'] // 1024} KB + kernel buffers); RSS {f['rss_warm_mib']} -> max "
        f"{f['rss_max_mib']} MiB",
        failed,
        f,
        sizes.long,
    )


# -- junk against the recording ----------------------------------------------------------------
def _recorded(rec_dir: Path) -> tuple[int, dict[str, int], dict[str, int]]:
    """Bytes of every recording in rec_dir; messages and message bytes per topic."""
    from mcap.reader import make_reader

    total = 0
    count: Counter[str] = Counter()
    size: Counter[str] = Counter()
    for path in sorted(rec_dir.glob("*.mcap")):
        total += path.stat().st_size
        with path.open("rb") as fh:
            for _, channel, message in make_reader(fh).iter_messages():
                count[channel.topic] += 1
                size[channel.topic] += len(message.data)
    return total, dict(count), dict(size)


# what a session records of what it received (a junk datagram could only grow these); the
# rest is the engine's per-tick output and the once-a-second stats, whose sizes follow how
# many ticks and seconds a run lasted on a loaded machine, not the junk
INPUT_TOPICS = (schemas.RAW, schemas.RANGES, schemas.VEHICLES, schemas.TRUTH, schemas.CONTROL)


def _input_bytes(size: dict[str, int]) -> int:
    """Message bytes on the topics that record input (INPUT_TOPICS)."""
    return sum(size.get(topic, 0) for topic in INPUT_TOPICS)


async def _junk_run(sizes: Sizes, rec_dir: Path, junk: bool) -> dict[str, Any]:
    udp = free_udp_port()
    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{udp}",), port=0, record=True, record_dir=str(rec_dir)
    )
    service, stop, task = await started_service(cfg)
    emu = EmulatorConfig(robots=9, radius_m=0.6, noise_std_m=0.01, seed=5)
    vehicles = in_child(emulate, emu, f"udpout:127.0.0.1:{udp}", sizes.attack_s)
    jobs = [asyncio.wrap_future(vehicles)]
    if junk:
        args = (udp, sizes.attack_s, "random", sizes.junk_mbit, 16, 7)
        jobs.append(asyncio.wrap_future(in_child(flood, *args)))
    done = await asyncio.gather(*jobs)
    await asyncio.sleep(0.5)
    st = ingest_stats(service)
    drops = sum(service.links.inbox.drops().values())
    stop.set()
    await task
    size, topics, topic_bytes = _recorded(rec_dir)
    return {
        "bytes": size,
        "input_bytes": _input_bytes(topic_bytes),
        "raw": topics.get("/mavlink/raw", 0),
        "ticks": topics.get("/ticks", 0),
        "sent": done[0].datagrams,
        "junk": done[1] if junk else None,
        "unrecorded": int(st.get("unrecorded_datagrams", 0)),
        "inbox_drops": drops,
        "seq_lost": int(st.get("lost", 0)),
    }


@case("attacks")
def junk_disk(sizes: Sizes) -> Row:
    """A recording with and without a random-junk flood: the growth the junk adds."""
    with tempfile.TemporaryDirectory(prefix="dcl-junk-") as tmp:
        a_dir, b_dir = Path(tmp) / "clean", Path(tmp) / "junk"
        a_dir.mkdir()
        b_dir.mkdir()
        a = asyncio.run(_junk_run(sizes, a_dir, junk=False))
        b = asyncio.run(_junk_run(sizes, b_dir, junk=True))
    j = b["junk"]
    d = sizes.attack_s
    extra_mb = (b["input_bytes"] - a["input_bytes"]) / 1e6
    per_10min = extra_mb * 600 / d
    f = {
        "seconds": d,
        "clean_bytes": a["bytes"],
        "junk_run_bytes": b["bytes"],
        "clean_input_bytes": a["input_bytes"],
        "junk_run_input_bytes": b["input_bytes"],
        "extra_mb": round(extra_mb, 3),
        "extra_mb_per_10_min": round(per_10min, 3),
        "junk_datagrams": j["datagrams"],
        "junk_mb_per_min": round(j["bytes"] / 1e6 * 60 / j["seconds"], 1),
        "junk_mbit_s": round(j["mbit_s"], 1),
        "junk_scanned_unrecorded": b["unrecorded"],
        "junk_dropped_in_inbox": b["inbox_drops"],
        "raw_recorded": b["raw"],
        "vehicle_datagrams": b["sent"],
        "clean_raw_recorded": a["raw"],
        "clean_vehicle_datagrams": a["sent"],
        "vehicle_frames_lost": b["seq_lost"],
        "clean_ticks": a["ticks"],
        "junk_run_ticks": b["ticks"],
    }
    failed = []
    if per_10min >= 1.0:
        failed.append(f"junk grew the recording by {per_10min:.2f} MB per 10 min")
    if b["raw"] > b["sent"]:
        failed.append(f"{b['raw']} raw datagrams recorded, the vehicles sent {b['sent']}")
    if b["unrecorded"] + b["inbox_drops"] < 0.5 * j["datagrams"]:
        failed.append(f"the service saw {b['unrecorded']} of {j['datagrams']} junk datagrams")
    return row(
        "junk_disk",
        "attacks",
        f"the recording service with 9 emulated robots, {d:g} s with and {d:g} s without "
        "random-junk datagrams from 16 sources; the bytes recorded for input (raw frames, "
        "ranges, vehicles, truth, control) compared. Before: every "
        "datagram was recorded, random junk grew a recording by 432 MB in 10 s (issue 11)",
        f"{j['datagrams']} junk datagrams, {f['junk_mb_per_min']} MB/min "
        f"({f['junk_mbit_s']} Mbit/s); {b['sent']} vehicle datagrams",
        f"input recorded {a['input_bytes'] / 1e3:.1f} KB clean vs {b['input_bytes'] / 1e3:.1f} KB "
        f"under junk ({b['raw']} vs {a['raw']} raw datagrams): {extra_mb * 1e3:+.1f} KB, "
        f"{per_10min:+.3f} MB per 10 min (files {a['bytes'] / 1e6:.2f} vs {b['bytes'] / 1e6:.2f} "
        f"MB with {a['ticks']} vs {b['ticks']} ticks); {b['unrecorded']} junk "
        f"datagrams scanned and not recorded, {b['inbox_drops']} dropped in the inbox",
        failed,
        f,
        sizes.long,
    )


# -- fake frame headers from one source --------------------------------------------------------
def kernel_udp_drops() -> int:
    """The kernel's count of UDP datagrams dropped on full receive buffers, machine-wide
    (Linux `/proc/net/snmp` RcvbufErrors; -1 where there is none)."""
    try:
        with open("/proc/net/snmp") as f:
            head, values = [line.split() for line in f if line.startswith("Udp:")][:2]
        return int(values[head.index("RcvbufErrors")])
    except (OSError, ValueError):
        return -1


async def _scanner(sizes: Sizes, kind: str = "fake_headers") -> dict[str, Any]:
    kernel_drops_0 = kernel_udp_drops()
    udp = free_udp_port()
    cfg = ServiceConfig(links=(f"udpin:127.0.0.1:{udp}",), port=0, record=False)
    service, stop, task = await started_service(cfg)
    emu = EmulatorConfig(robots=25, radius_m=0.4, noise_std_m=0.01, seed=6)
    vehicles = asyncio.wrap_future(
        in_child(emulate, emu, f"udpout:127.0.0.1:{udp}", sizes.attack_s)
    )
    attacker = asyncio.wrap_future(
        in_child(flood, udp, sizes.attack_s, kind, sizes.flood_mbit, 1, 8)
    )
    emu_stats, fl = await asyncio.gather(vehicles, attacker)
    await asyncio.sleep(1.0)
    st = ingest_stats(service)
    drops = sum(service.links.inbox.drops().values())
    stop.set()
    await task
    vs = [v for v in st.get("vehicles", []) if int(v["system_id"]) != 99]  # 99: the flood
    packets = sum(int(v["packets"]) for v in vs)
    lost = sum(int(v["lost"]) for v in vs)
    return {
        "seconds": sizes.attack_s,
        "flood_datagrams": fl["datagrams"],
        "flood_frames_per_s": round(fl["frames"] / fl["seconds"]),
        "flood_mbit_s": round(fl["mbit_s"], 1),
        "flood_mbit_asked": sizes.flood_mbit,
        "vehicles": len(vs),
        "vehicle_frames_sent": emu_stats.frames,
        "vehicle_packets": packets,
        "vehicle_lost": lost,
        "vehicle_loss_pct": round(100 * lost / max(packets + lost, 1), 3),
        "cut_short": int(st.get("cut_short", 0)),
        "inbox_drops": drops,
        "kernel_drops": kernel_udp_drops() - kernel_drops_0 if kernel_drops_0 >= 0 else -1,
        "ranges_in": service.session.counters.ranges,
    }


@case("attacks")
def scanner_flood(sizes: Sizes) -> Row:
    """One source floods fake-header datagrams at ~100 Mbit/s beside 25 real vehicles."""
    f = asyncio.run(_scanner(sizes))
    failed = []
    if f["vehicles"] < 25 or f["vehicle_loss_pct"] >= 1.0:
        failed.append(f"{f['vehicles']} vehicles, {f['vehicle_loss_pct']}% of packets lost")
    if f["cut_short"] + f["inbox_drops"] <= 0:
        failed.append("the flood never reached the scanner")
    return row(
        "scanner_flood",
        "attacks",
        "25 emulated vehicles (one process) and one source flooding 1472-byte datagrams of "
        "0xFE (each byte a fake MAVLink 1 header of a known 254-byte message; another "
        "process) into the service; loss from the vehicles' sequence numbers. Before: "
        "at 105 Mbit/s of crafted headers the vehicles lost 41% (issue 11)",
        f"{f['seconds']:g} s, {f['flood_datagrams']} flood datagrams at {f['flood_mbit_s']} "
        f"Mbit/s (asked {f['flood_mbit_asked']:g}), {f['vehicle_frames_sent']} vehicle frames",
        f"{f['vehicle_lost']} vehicle frames by sequence ({f['vehicle_loss_pct']}%); the "
        f"flood: {f['cut_short']} datagrams cut short by the scan budget, "
        f"{f['inbox_drops']} dropped in its own inbox queue",
        failed,
        f,
        sizes.long,
    )


@case("attacks")
def valid_flood(sizes: Sizes) -> Row:
    """One source floods CRC-valid frames at ~100 Mbit/s beside 25 real vehicles."""
    f = asyncio.run(_scanner(sizes, "valid_frames"))
    failed = []
    if f["vehicles"] < 25 or f["vehicle_loss_pct"] >= 1.0:
        failed.append(f"{f['vehicles']} vehicles, {f['vehicle_loss_pct']}% of packets lost")
    if f["inbox_drops"] <= 0 and sizes.judge_timing:
        failed.append("the flood never filled its inbox queue")
    return row(
        "valid_flood",
        "attacks",
        "25 emulated vehicles (one process) and one source (system 99, another process) "
        "flooding datagrams of 70 CRC-valid HEARTBEATs into the service; loss from the "
        "vehicles' sequence numbers, the kernel's drops from /proc/net/snmp (machine-wide). "
        "Before: a flood of valid frames from one source (731k frames/s) cost the others "
        "79% of their packets; then, with the fair inbox, 0% in most runs and 18-30% in "
        "some, lost in the kernel's receive buffer while the loop read one datagram per "
        "system call (issue 11)",
        f"{f['seconds']:g} s, {f['flood_datagrams']} flood datagrams at {f['flood_mbit_s']} "
        f"Mbit/s ({f['flood_frames_per_s']} frames/s), {f['vehicle_frames_sent']} vehicle "
        "frames",
        f"{f['vehicle_lost']} vehicle frames by sequence ({f['vehicle_loss_pct']}%); the "
        f"flood: {f['inbox_drops']} datagrams dropped in its own inbox queue; "
        f"{f['kernel_drops']} datagrams dropped by the kernel on a full receive buffer",
        failed,
        f,
        sizes.long,
    )


# -- two honest tcpin clients ------------------------------------------------------------------
async def _tcpin(sizes: Sizes) -> dict[str, Any]:
    port = free_tcp_port()
    cfg = ServiceConfig(links=(f"tcpin:127.0.0.1:{port}",), port=0, record=False)
    service, stop, task = await started_service(cfg)
    n = sizes.tcpin_frames // 2
    sent = await asyncio.wrap_future(in_child(splitting_tcp_clients, port, n, 9))
    end = time.monotonic() + 5.0
    while service.session.counters.ranges < sent["frames_sent"] and time.monotonic() < end:
        await asyncio.sleep(0.1)
    st = ingest_stats(service)
    stop.set()
    await task
    return {
        "frames_sent": sent["frames_sent"],
        "ranges_in": service.session.counters.ranges,
        "packets": {int(v["system_id"]): int(v["packets"]) for v in st.get("vehicles", [])},
        "rejected": dict(st.get("rejected", {})),
    }


@case("attacks")
def tcpin_clients(sizes: Sizes) -> Row:
    """Two tcpin clients whose frames are cut at random boundaries and interleaved."""
    f = asyncio.run(_tcpin(sizes))
    failed = []
    if f["ranges_in"] != f["frames_sent"] or f["rejected"]:
        failed.append(f"{f['ranges_in']} of {f['frames_sent']} through, rejected {f['rejected']}")
    return row(
        "tcpin_clients",
        "attacks",
        "two TCP clients of one tcpin link (systems 2 and 3, another process) send DCL_RANGE "
        "frames, each cut at a random byte and the pieces of both interleaved. Before: one "
        "shared reassembly buffer let 511 of 1,000 frames through (issue 11)",
        f"{f['frames_sent']} frames",
        f"{f['frames_sent'] - f['ranges_in']} frames ({f['ranges_in']} of {f['frames_sent']} "
        f"through; rejected {f['rejected'] or 'nothing'})",
        failed,
        f,
        sizes.long,
    )
