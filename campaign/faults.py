"""Fault cases: SIGKILL while recording, the recording disk filling up, a vehicle going
silent, a vehicle rebooting (sequence numbers and signing timestamps restart), 30% loss."""

from __future__ import annotations

import asyncio
import heapq
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bridges.emulator import EmulatorConfig, Swarm, run_emulator
from bridges.ingest import Ingest
from bridges.mavlink import dialect
from campaign.errors import CampaignFailure, need
from campaign.harness import CLI, EMU, KEY, NS, T0_NS, feed, frames, free_udp_port, new_session
from campaign.registry import case
from campaign.report import Row, row
from campaign.sizes import Sizes
from dcl_gcs.app.config import ServiceConfig
from dcl_gcs.app.service import live_service
from dcl_gcs.app.session import Session
from dcl_gcs.errors import ConfigError

ALE_SLACK = 1.5  # a fault run's final ALE may be this much of the clean run's (+ 0.5 m)


# -- SIGKILL ---------------------------------------------------------------------------------
def record_then_kill(rec_dir: Path, kill_after_s: float) -> tuple[Path, int]:
    """Run `dcl-gcs serve` recording into rec_dir beside `dcl-gcs emulate`, SIGKILL the
    service after kill_after_s; returns (the cut recording, the kill time in ns)."""
    port = free_udp_port()
    serve = subprocess.Popen(
        [
            *CLI,
            "serve",
            "--port",
            "0",
            "--link",
            f"udpin:127.0.0.1:{port}",
            "--record-dir",
            str(rec_dir),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        line = serve.stdout.readline() if serve.stdout is not None else ""
        if "serving" not in line:
            raise ConfigError(f"dcl-gcs serve did not start (said {line.strip()!r})")
        emu = subprocess.Popen(
            [
                *CLI,
                "emulate",
                "--to",
                f"udpout:127.0.0.1:{port}",
                "--duration",
                str(kill_after_s + 2),
            ],
            stdout=subprocess.DEVNULL,
        )
        time.sleep(kill_after_s)
        killed_ns = time.time_ns()
        os.kill(serve.pid, signal.SIGKILL)
        serve.wait(5)
        emu.wait(15)
    finally:
        serve.kill()
    return next(rec_dir.glob("session-*.mcap")), killed_ns


@case("faults")
def sigkill(sizes: Sizes) -> Row:
    """`dcl-gcs serve` recording beside `dcl-gcs emulate`, SIGKILLed, then `logs recover`."""
    from logs.reader import open_session
    from logs.salvage import recover

    with tempfile.TemporaryDirectory(prefix="dcl-kill-") as tmp:
        rec_dir = Path(tmp)
        cut, killed_ns = record_then_kill(rec_dir, sizes.kill_after_s)
        fixed = rec_dir / "fixed.mcap"
        rc = subprocess.run(
            [*CLI, "logs", "recover", str(cut), "-o", str(fixed)], capture_output=True, text=True
        ).returncode
        report = recover(cut, rec_dir / "again.mcap")
        log = open_session(fixed)
        first_ns = min(m.log_time_ns for m in log.messages())
        last_ns = max(m.log_time_ns for m in log.messages())
        complete = log.complete
    gap_s = (killed_ns - last_ns) / NS
    f = {
        "recover_exit": rc,
        "messages": report.messages,
        "channels": report.channels,
        "source_cut": report.source_cut,
        "kept_s": round((last_ns - first_ns) / NS, 2),
        "missing_s": round(gap_s, 3),
        "salvaged_complete": complete,
    }
    failed = []
    if rc != 0 or not complete:
        failed.append(f"recover exit {rc}, salvaged file complete: {complete}")
    if gap_s > 1.6:
        failed.append(f"lost the last {gap_s:.2f} s")
    return row(
        "sigkill",
        "faults",
        "`dcl-gcs serve` recording while `dcl-gcs emulate` (25 robots) feeds it; SIGKILL, then "
        "`dcl-gcs logs recover` and a read-back of the salvaged file",
        f"{f['kept_s']} s recorded, {report.messages} messages salvaged",
        f"the last {gap_s:.2f} s before the kill (the unflushed chunk; flush every 1 s)",
        failed,
        f,
        sizes.long,
    )


# -- disk full -------------------------------------------------------------------------------
def _mount_small_tmpfs(path: Path, size_kib: int) -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(path)],
        capture_output=True,
    )
    return r.returncode == 0


async def _disk_full(sizes: Sizes, rec_dir: Path, out_dir: Path) -> dict[str, Any]:
    import httpx

    from logs.salvage import recover

    udp = free_udp_port()
    cfg = ServiceConfig(
        links=(f"udpin:127.0.0.1:{udp}",), port=0, record=True, record_dir=str(rec_dir)
    )
    service = live_service(cfg)
    stop = asyncio.Event()
    task = await service.start(stop)
    emu_stop = asyncio.Event()
    emu = asyncio.create_task(
        run_emulator(
            EmulatorConfig(robots=49, radius_m=0.4, noise_std_m=0.01),
            f"udpout:127.0.0.1:{udp}",
            emu_stop,
        )
    )
    rec = need(service.recording.recorder, "the service started without a recorder")
    last_ok = rec.health
    t0 = time.monotonic()
    while rec.health.ok and time.monotonic() - t0 < 60:
        last_ok = rec.health
        await asyncio.sleep(0.05)
    failed_at_ns = time.time_ns()
    ticks_at_fail = service.session.counters.ticks
    await asyncio.sleep(2.0)
    base = f"http://127.0.0.1:{service.http_port}/api/v1"
    async with httpx.AsyncClient() as client:
        health = (await client.get(f"{base}/health")).json()
        est = await client.get(f"{base}/estimates")
    ticks_after = service.session.counters.ticks - ticks_at_fail
    emu_stop.set()
    await emu
    stop.set()
    await task
    final = rec.health
    on_disk = rec.path.stat().st_size
    rep = recover(rec.path, out_dir / "salvaged.mcap")
    return {
        "fill_after_s": round(time.monotonic() - t0 - 2.0, 2),
        "error": final.error,
        "health_status": health.get("status"),
        "health_problems": health.get("problems"),
        "estimates_status": est.status_code,
        "ticks_after_fill": ticks_after,
        "bytes_flushed_before_fill": last_ok.bytes_written,
        "bytes_on_disk": on_disk,
        "messages_before_fill": last_ok.messages,
        "messages_salvaged": rep.messages,
        "salvaged_until_s_before_fill": round((failed_at_ns - rep.last_log_time_ns) / NS, 2),
        "write_failures": final.write_failures,
    }


@case("faults")
def disk_full(sizes: Sizes) -> Row:
    """Record onto a 512 KiB tmpfs until it is full; the service must go on and say so."""
    with tempfile.TemporaryDirectory(prefix="dcl-full-") as tmp:
        mnt, out = Path(tmp) / "disk", Path(tmp) / "out"
        mnt.mkdir()
        out.mkdir()
        if not _mount_small_tmpfs(mnt, 512):
            return row(
                "disk_full", "faults", "record onto a 512 KiB tmpfs", "-", "-",
                ["needs root to mount a small tmpfs"], {}, sizes.long,
            )  # fmt: skip
        try:
            f = asyncio.run(_disk_full(sizes, mnt, out))
        finally:
            subprocess.run(["umount", str(mnt)], capture_output=True)
    failed = []
    if f["health_status"] != "degraded" or not any(
        "recording" in p for p in f["health_problems"] or []
    ):
        failed.append(f"health said {f['health_status']} {f['health_problems']}")
    if f["ticks_after_fill"] < (10 if sizes.judge_timing else 1) or f["estimates_status"] != 200:
        failed.append(f"{f['ticks_after_fill']} ticks in 2 s after the fill")
    if f["bytes_on_disk"] < f["bytes_flushed_before_fill"]:
        failed.append("bytes flushed before the fill are gone")
    if f["messages_salvaged"] <= 0 or f["salvaged_until_s_before_fill"] > 2.0:
        failed.append(f"salvage kept up to {f['salvaged_until_s_before_fill']} s before the fill")
    return row(
        "disk_full",
        "faults",
        "the real service records 49 robots onto a 512 KiB tmpfs until ENOSPC; health, "
        "ticks and /estimates checked after it; the cut file salvaged and read back",
        f"full after {f['fill_after_s']} s; {f['ticks_after_fill']} ticks in the 2 s after",
        f"{f['messages_salvaged']} messages salvaged, up to {f['salvaged_until_s_before_fill']} s "
        f"before the fill (the chunk that did not fit); health '{f['health_status']}'",
        failed,
        f,
        sizes.long,
    )


# -- synthetic vehicle faults ----------------------------------------------------------------
def _system(data: bytes) -> int:
    return data[5] if data[:1] == b"\xfd" else data[3]


def _without(data: bytes, x: int) -> bytes:
    """The datagram without system x's frames (goodbye datagrams mix systems)."""
    fs = frames(data)
    if all(f.system_id != x for f in fs):
        return data
    return b"".join(f.raw for f in fs if f.system_id != x)


def _stream(cfg: EmulatorConfig, duration_s: float, t0_ns: int, boot_ns: int) -> Iterator[Any]:
    swarm = Swarm(cfg, signing_t0_unix_ns=boot_ns)
    return ((dg.t_ns, dg.data) for dg in swarm.datagrams(duration_s, t0_ns=t0_ns))


def _late_ale(s: Session) -> float:
    """Mean ALE over the last quarter of the run's ticks (one tick's ALE is noisy)."""
    hist = [a for _, a in s.ale_history]
    return float(np.mean(hist[-max(1, len(hist) // 4) :])) if hist else float("inf")


def _clean_ale(duration_s: float, cfg: EmulatorConfig = EMU, key: bytes | None = None) -> float:
    s = new_session(key)
    feed(_stream(cfg, duration_s, T0_NS, T0_NS), s, T0_NS + int(duration_s * NS))
    return _late_ale(s)


def _vehicle_gap(sizes: Sizes, reboot: bool) -> dict[str, Any]:
    """Vehicle X is heard until T1, silent until T2, then heard again: with its sequence
    continued (silence) or restarted with new signing timestamps (reboot)."""
    d = sizes.fault_s
    x = 5
    t1, t2 = T0_NS + int(0.3 * d * NS), T0_NS + int(0.3 * d * NS) + 7 * NS
    cfg = EMU if not reboot else EmulatorConfig(**{**EMU.__dict__, "signing_key": KEY})
    key = cfg.signing_key
    before = [
        (t, b)
        for t, b in (
            (t, _without(b, x) if t >= t1 else b) for t, b in _stream(cfg, d, T0_NS, T0_NS)
        )
        if b
    ]
    last_seq = max((f.seq for t, b in before if _system(b) == x for f in frames(b)), default=0)
    b_swarm = Swarm(cfg, signing_t0_unix_ns=t2 if reboot else T0_NS)
    if not reboot:  # silence: the vehicle's own sequence just goes on
        b_swarm._mavs[x - 1].seq = (_last_in_time(before, x) + 1) & 0xFF
    after = [
        (dg.t_ns, dg.data)
        for dg in b_swarm.datagrams(d - (t2 - T0_NS) / NS, t0_ns=t2)
        if _system(dg.data) == x
    ]
    merged = list(heapq.merge(before, after, key=lambda p: p[0]))
    ranges_from_x = sum(
        1 for t, b in after for f in frames(b) if f.msg_id == dialect().MAVLINK_MSG_ID_DCL_RANGE
    )
    s = new_session(key)
    ingest = s.ingest
    if not isinstance(ingest, Ingest):
        raise CampaignFailure("the session has no MAVLink ingest to read the vehicles from")
    feed([p for p in merged if p[0] < t2 - NS // 10], s, t2 - NS // 5)
    up_in_gap = _vehicle(ingest, x, t2 - NS // 10)["up"]
    ranges_before = _vehicle(ingest, x, t2)["ranges"]
    feed([p for p in merged if p[0] >= t2 - NS // 10], s, T0_NS + int(d * NS))
    v = _vehicle(ingest, x, T0_NS + int(d * NS))
    others_lost = sum(w.lost for w in ingest.vehicles(T0_NS + int(d * NS)) if w.system_id != x)
    need(s.latest_score, "the session scored no estimate against the truth")
    latest = need(s.latest, "the session made no estimate")
    return {
        "seconds": d,
        "silent_s": (t2 - t1) / NS,
        "last_seq_before": last_seq,
        "up_during_gap": up_in_gap,
        "up_after": v["up"],
        "ranges_after_sent": ranges_from_x,
        "ranges_after_taken": v["ranges"] - ranges_before,
        "lost_counted": v["lost"],
        "out_of_order": v["out_of_order"],
        "others_lost": others_lost,
        "signing_rejected": v["signing_rejected"],
        "in_estimate": x in latest.robot_ids,
        "ale": _late_ale(s),
        "clean_ale": _clean_ale(d, cfg, key),
    }


def _last_in_time(datagrams: list[tuple[int, bytes]], x: int) -> int:
    seqs = [f.seq for t, b in datagrams if _system(b) == x for f in frames(b)]
    return seqs[-1] if seqs else 0


def _vehicle(ingest: Ingest, x: int, now_ns: int) -> dict[str, Any]:
    return next(v.as_dict() for v in ingest.vehicles(now_ns) if v.system_id == x)


def _gap_checks(f: dict[str, Any]) -> list[str]:
    failed = []
    if f["up_during_gap"] or not f["up_after"]:
        failed.append(f"up during the gap {f['up_during_gap']}, after {f['up_after']}")
    if f["ranges_after_taken"] != f["ranges_after_sent"]:
        failed.append(f"took {f['ranges_after_taken']} of {f['ranges_after_sent']} ranges after")
    if f["lost_counted"] or f["others_lost"]:
        failed.append(f"counted {f['lost_counted']} lost ({f['others_lost']} for the others)")
    if f["signing_rejected"]:
        failed.append(f"{f['signing_rejected']} frames rejected by signing")
    if not f["in_estimate"] or f["ale"] > ALE_SLACK * f["clean_ale"] + 0.5:
        failed.append(f"late ALE {f['ale']:.3f} vs {f['clean_ale']:.3f} without the fault")
    return failed


@case("faults")
def silence(sizes: Sizes) -> Row:
    f = _vehicle_gap(sizes, reboot=False)
    return row(
        "silence",
        "faults",
        "vehicle 5 of 25 stops sending for 7 s and comes back (its sequence goes on); "
        "fed through the session (ingest + engine), down/up state, ranges and ALE checked",
        f"{f['seconds']:g} s, {f['ranges_after_sent']} ranges after the return",
        f"{f['ranges_after_sent'] - f['ranges_after_taken']} ranges; {f['lost_counted']} "
        f"counted lost; late ALE {f['ale']:.3f} (clean {f['clean_ale']:.3f})",
        _gap_checks(f),
        f,
        sizes.long,
    )


@case("faults")
def reboot(sizes: Sizes) -> Row:
    f = _vehicle_gap(sizes, reboot=True)
    failed = _gap_checks(f)
    return row(
        "reboot",
        "faults",
        "signing on; vehicle 5 of 25 reboots (7 s down): sequence from 0, signing timestamps "
        "from its boot time; loss/replay counting, ranges and ALE checked",
        f"{f['seconds']:g} s, {f['ranges_after_sent']} ranges after the reboot",
        f"{f['ranges_after_sent'] - f['ranges_after_taken']} ranges; {f['lost_counted']} "
        f"counted lost, {f['out_of_order']} out of order, {f['signing_rejected']} rejected; "
        f"late ALE {f['ale']:.3f} (clean {f['clean_ale']:.3f})",
        failed,
        f,
        sizes.long,
    )


@case("faults")
def link_loss(sizes: Sizes) -> Row:
    """30% of frames dropped on the link: loss counted exactly, the engine goes on."""
    d = sizes.fault_s
    cfg = EmulatorConfig(**{**EMU.__dict__, "loss_pct": 30.0})
    swarm = Swarm(cfg, signing_t0_unix_ns=T0_NS)
    s = new_session(None)
    feed(((dg.t_ns, dg.data) for dg in swarm.datagrams(d, t0_ns=T0_NS)), s, T0_NS + int(d * NS))
    st = need(s.report(T0_NS + int(d * NS)), "the session has no MAVLink ingest")
    need(s.latest_score, "the session scored no estimate against the truth")
    f = {
        "seconds": d,
        "frames_sent": swarm.stats.frames,
        "dropped": swarm.stats.dropped,
        "lost_counted": st.lost,
        "ranges_in": s.counters.ranges,
        "ale": _late_ale(s),
        "clean_ale": _clean_ale(d),
        "robots": len(s.latest.robot_ids) if s.latest else 0,
        "divergences": s.engine.divergences,
    }
    f["ticks_over_twice_clean_ale"] = sum(a > 2 * f["clean_ale"] for _, a in s.ale_history)
    failed = []
    if f["lost_counted"] != f["dropped"]:
        failed.append(f"counted {f['lost_counted']} lost, {f['dropped']} were dropped")
    if f["ale"] > ALE_SLACK * f["clean_ale"] + 0.5 or f["robots"] != cfg.robots:
        failed.append(f"late ALE {f['ale']:.3f} vs {f['clean_ale']:.3f}, {f['robots']} robots")
    return row(
        "link_loss",
        "faults",
        "the emulator drops 30% of frames (25 robots, noise 0.01 m) into the session; "
        "loss counted from sequence numbers vs what was dropped; ALE vs a loss-free run",
        f"{d:g} s, {f['frames_sent'] + f['dropped']} frames, {f['dropped']} dropped",
        f"nothing beyond the link: {f['lost_counted']} counted lost of {f['dropped']} dropped; "
        f"late ALE {f['ale']:.3f} (loss-free {f['clean_ale']:.3f}); "
        f"{f['ticks_over_twice_clean_ale']} ticks above twice the loss-free ALE",
        failed,
        f,
        sizes.long,
    )
