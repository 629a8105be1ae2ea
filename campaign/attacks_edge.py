"""Attack cases at the service's edges (issue 11): the web side (cross-origin WebSocket,
DNS rebinding, NaN bodies, huge bodies), identity (refused system ids, spoofed truth,
HEARTBEAT-only vehicles) and decompression bombs in recordings.

The "before" figures each case quotes are the issue's measurements of the old code.
"""

from __future__ import annotations

import asyncio
import math
import tempfile
import time
from pathlib import Path
from typing import Any

from bridges.emulator import EmulatorConfig, Swarm
from campaign.attack_peers import identity_attacker, in_child
from campaign.attacks import AUTH, TOKEN, started_service
from campaign.harness import free_udp_port
from campaign.load import emulate
from campaign.mcap_bombs import (
    BOMB_ALLOWANCE_MB,
    BOMBS,
    READERS,
    clean_peaks,
    run_measured,
    session_head,
)
from campaign.registry import case
from campaign.report import Row, row
from campaign.sizes import Sizes
from dcl_gcs.app.config import ServiceConfig

BIG_BODY_MB = 50


# -- the web side ------------------------------------------------------------------------------
async def _web(sizes: Sizes) -> dict[str, Any]:
    import httpx
    from websockets.asyncio.client import connect
    from websockets.exceptions import InvalidStatus
    from websockets.typing import Origin

    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{free_udp_port()}",), port=0, record=False, token=TOKEN
    )
    service, stop, task = await started_service(cfg)
    host = f"127.0.0.1:{service.http_port}"
    f: dict[str, Any] = {}
    try:
        try:
            async with connect(f"ws://{host}/api/v1/stream", origin=Origin("http://evil.example")):
                f["foreign_origin"] = "accepted"
        except InvalidStatus as exc:
            f["foreign_origin"] = f"refused, HTTP {exc.response.status_code}"
        async with connect(f"ws://{host}/api/v1/stream", origin=Origin(f"http://{host}")) as ws:
            await ws.ping()
            f["own_origin"] = "accepted"
        async with httpx.AsyncClient(base_url=f"http://{host}", timeout=60) as http:
            r = await http.get("/api/v1/estimates", headers={"Host": "evil.example"})
            f["rebinding_host_status"] = r.status_code
            body = '{"alpha": NaN, "radius_m": Infinity}'
            r = await http.put(
                "/api/v1/engine/config",
                content=body,
                headers={**AUTH, "Content-Type": "application/json"},
            )
            f["nan_status"] = r.status_code
            f["nan_echoed"] = "nan" in r.text.lower() or "infinity" in r.text.lower()
            status_code, took_s, answer, pushed = await _big_body(host, BIG_BODY_MB << 20)
            f["big_body_ms"] = round(took_s * 1e3, 1)
            f["big_body_status"] = status_code
            f["big_body_response_bytes"] = answer
            f["big_body_bytes_sent_before_answer"] = pushed
            m = (await http.get("/api/v1/metrics")).json()
            f["rejected"] = {k: v for k, v in m["rejected"].items() if k.startswith("http_")}
    finally:
        stop.set()
        await task
    return f


async def _big_body(host: str, size: int) -> tuple[int, float, int, int]:
    """PUT a body of `size` bytes (declared in Content-Length) over a raw connection, pushing
    it while waiting for the answer: (status, seconds to the answer, its bytes, body bytes
    pushed before it came)."""
    h, _, port = host.rpartition(":")
    reader, writer = await asyncio.open_connection(h, int(port))
    head = (
        f"PUT /api/v1/engine/config HTTP/1.1\r\nHost: {host}\r\n"
        f"Authorization: Bearer {TOKEN}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {size}\r\n\r\n"
    ).encode()
    t0 = time.perf_counter()
    writer.write(head)
    answer = asyncio.create_task(reader.read(65536))
    chunk = b"x" * (64 << 10)
    pushed = 0
    try:
        while not answer.done() and pushed < size:
            writer.write(chunk)
            pushed += len(chunk)
            await asyncio.wait([answer], timeout=0.001)
        data = await asyncio.wait_for(answer, 60)
    except (ConnectionError, OSError):
        data = await asyncio.wait_for(answer, 5) if not answer.cancelled() else b""
    took = time.perf_counter() - t0
    writer.close()
    first = data.split(b"\r\n", 1)[0].split()
    code = int(first[1]) if len(first) > 1 and first[1].isdigit() else 0
    return code, took, len(data), pushed


@case("attacks")
def web_side(sizes: Sizes) -> Row:
    """A foreign web page's WebSocket, DNS rebinding, NaN in a body, a 50 MB body."""
    f = asyncio.run(_web(sizes))
    failed = []
    if not f["foreign_origin"].startswith("refused") or f["own_origin"] != "accepted":
        failed.append(f"foreign Origin {f['foreign_origin']}, own Origin {f['own_origin']}")
    if f["rebinding_host_status"] != 400:
        failed.append(f"Host: evil.example gave {f['rebinding_host_status']}")
    if f["nan_status"] != 422 or f["nan_echoed"]:
        failed.append(f"NaN body gave {f['nan_status']} (echoed: {f['nan_echoed']})")
    if f["big_body_status"] != 413 or f["big_body_response_bytes"] > 500:
        failed.append(f"{BIG_BODY_MB} MB body gave {f['big_body_status']}")
    if f["big_body_ms"] > 1000 and sizes.judge_timing:
        failed.append(f"{BIG_BODY_MB} MB body took {f['big_body_ms']} ms")
    return row(
        "web_side",
        "attacks",
        "the real service (token set): a WebSocket from Origin http://evil.example and one "
        "from its own origin; REST with Host: evil.example (DNS rebinding); an "
        "authenticated PUT with NaN/Infinity; a 50 MB PUT body, timed. Before: any Origin "
        "and Host were served, NaN gave a 500, a 50 MB body took 30 s and was echoed "
        "(issue 11)",
        "5 requests",
        f"nothing: foreign Origin {f['foreign_origin']} (closed with 1008 before accept), "
        f"own accepted; rebinding Host {f['rebinding_host_status']}; NaN {f['nan_status']} "
        f"without echo; 50 MB body {f['big_body_status']} in {f['big_body_ms']} ms "
        f"({f['big_body_response_bytes']} B answer, "
        f"{f['big_body_bytes_sent_before_answer'] >> 10} KB of the body pushed by then)",
        failed,
        f,
        sizes.long,
    )


# -- identity ----------------------------------------------------------------------------------
async def _identity(sizes: Sizes) -> dict[str, Any]:
    import httpx

    udp = free_udp_port()
    cfg = ServiceConfig(links=(f"udpin:127.0.0.1:{udp}",), port=0, record=False, radius_m=0.6)
    service, stop, task = await started_service(cfg)
    emu = EmulatorConfig(robots=9, radius_m=0.6, noise_std_m=0.01, seed=10)
    spoofed = 5
    try:
        vehicles = asyncio.wrap_future(
            in_child(emulate, emu, f"udpout:127.0.0.1:{udp}", sizes.attack_s)
        )
        attacker = asyncio.wrap_future(in_child(identity_attacker, udp, sizes.attack_s, spoofed))
        _, sent = await asyncio.gather(vehicles, attacker)
        await asyncio.sleep(0.5)
        async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{service.http_port}") as http:
            metrics = (await http.get("/api/v1/metrics")).json()
            robots = (await http.get("/api/v1/robots")).json()
            est = (await http.get("/api/v1/estimates")).json()
    finally:
        stop.set()
        await task
    truth = Swarm(emu).scenario.truth_m
    shown = {int(p["id"]): (p["x_m"], p["y_m"]) for p in est.get("truth") or []}
    off = max(
        (math.dist(shown[r], truth[r - 1]) for r in shown if 1 <= r <= len(truth)), default=-1.0
    )
    rejected = metrics["rejected"]
    return {
        "sent": sent,
        "refused_broadcast": int(rejected.get("broadcast_system_id", 0)),
        "refused_gcs_id": int(rejected.get("gcs_system_id", 0)),
        "refused_spoofed_truth": int(rejected.get("spoofed_truth", 0)),
        "ale": est.get("ale"),
        "truth_max_off_m": round(off, 6),
        "truth_robots": len(shown),
        "listed": sorted(int(r["id"]) for r in robots),
        "engine_robots": sorted(int(r["id"]) for r in est["robots"]),
    }


@case("attacks")
def identity(sizes: Sizes) -> Row:
    """System ids 0 and 255, spoofed ground truth and a HEARTBEAT-only vehicle, beside 9."""
    f = asyncio.run(_identity(sizes))
    s = f["sent"]
    failed = []
    if f["refused_broadcast"] < s["from_0"] or f["refused_gcs_id"] < s["from_255"]:
        failed.append(
            f"refused {f['refused_broadcast']} of {s['from_0']} from 0, "
            f"{f['refused_gcs_id']} of {s['from_255']} from 255"
        )
    if f["refused_spoofed_truth"] < s["spoofed_truth"]:
        failed.append(f"refused {f['refused_spoofed_truth']} of {s['spoofed_truth']} spoofs")
    ale = f["ale"]
    if ale is None or not math.isfinite(ale) or ale > 100 or not 0 <= f["truth_max_off_m"] < 1e-3:
        failed.append(f"ALE {ale}, truth off by {f['truth_max_off_m']} m")
    bad = {0, 255} & set(f["listed"] + f["engine_robots"])
    if bad or 77 not in f["listed"] or 77 in f["engine_robots"]:
        failed.append(f"listed {f['listed']}, engine robots {f['engine_robots']}")
    return row(
        "identity",
        "attacks",
        "beside 9 emulated robots: HEARTBEAT + DCL_RANGE from system ids 0 and 255, a "
        "DCL_GROUND_TRUTH at 1e19 m for robot 5 from vehicle 7 (not the truth source), a "
        "HEARTBEAT-only vehicle 77; read back through /metrics, /robots, /estimates. "
        "Before: 0 and 255 became robots, a spoofed truth pushed the ALE to 2e39, a "
        "HEARTBEAT alone made an engine robot (issue 11)",
        f"{sizes.attack_s:g} s, {sum(s.values())} hostile frames",
        f"nothing: refused {f['refused_broadcast']} from id 0, {f['refused_gcs_id']} from 255, "
        f"{f['refused_spoofed_truth']} spoofed truths (ALE {ale:.3g}, truth as the emulator's "
        f"within {f['truth_max_off_m']:.1g} m); vehicle 77 listed in /robots, not an engine "
        f"robot ({len(f['engine_robots'])} are)",
        failed,
        f,
        sizes.long,
    )


# -- decompression bombs -----------------------------------------------------------------------
@case("attacks")
def mcap_bombs(sizes: Sizes) -> Row:
    """The four bomb files through the CLI readers, each a subprocess: peak RSS."""
    peaks: dict[str, dict[str, float]] = {}
    failed = []
    sizes_kb: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="dcl-bombs-") as tmp:
        root = Path(tmp)
        head, good = session_head(root)
        clean = clean_peaks(head, root, list(sizes.bomb_readers))
        for name, build in BOMBS.items():
            path = root / f"{name}.mcap"
            path.write_bytes(head + build())
            sizes_kb[name] = path.stat().st_size // 1024
            peaks[name] = {}
            for reader in sizes.bomb_readers:
                work = root / f"{name}-{reader.replace(' ', '-')}"
                work.mkdir()
                args = [a.format(f=path, d=work) for a in READERS[reader]]
                rc, text, peak_mb = run_measured(args, work)
                peaks[name][reader] = round(peak_mb, 1)
                if peak_mb >= clean[reader] + BOMB_ALLOWANCE_MB:
                    failed.append(
                        f"{reader} peaked at {peak_mb:.0f} MB on {name} "
                        f"({clean[reader]:.0f} MB without the bomb)"
                    )
                if "Traceback" in text or rc not in (0, 1, 2) or "chunk at offset" not in text:
                    failed.append(f"{reader} on {name}: exit {rc}, {text.strip()[-120:]!r}")
    top = max(v for p in peaks.values() for v in p.values())
    cells = "; ".join(
        f"{n} ({sizes_kb[n]} KB): " + ", ".join(f"{r} {mb:g}" for r, mb in p.items())
        for n, p in peaks.items()
    )
    return row(
        "mcap_bombs",
        "attacks",
        "a real recording cut after its chunks, then a bomb chunk (zstd declaring 2 GiB; "
        "zstd holding 1 GiB behind a 1 MiB declaration; lz4 holding 512 MiB; opcode-0 "
        "flood), each through the CLI readers as subprocesses, peak RSS (VmHWM). Before: "
        "a 64 KB file drove every reader to 2.2 GB, an 8.6 MB lz4 file to 4.2 GB (issue 11)",
        f"{len(BOMBS)} files x {len(sizes.bomb_readers)} readers ({good} good messages each)",
        f"nothing: peak RSS at most {top:g} MB (limit: each reader's peak without the bomb, "
        f"{', '.join(f'{r} {mb:.0f}' for r, mb in clean.items())} MB, + {BOMB_ALLOWANCE_MB}); "
        f"MB by file: {cells}",
        failed,
        {"peak_mb": peaks, "clean_peak_mb": clean, "file_kb": sizes_kb, "good_messages": good},
        sizes.long,
    )
