"""The attackers and the honest peers of the attack cases, each run in its own process
(`in_child`), so that they do not share the service's GIL: per-vehicle UDP sockets beside
junk sources, floods paced to a bit rate, a TCP client that never reads, TCP clients that
split frames at random boundaries."""

from __future__ import annotations

import selectors
import socket
import struct
import time
from collections import defaultdict
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from bridges.emulator import EmulatorConfig, Swarm
from campaign.harness import frames

T = TypeVar("T")
NS = 1_000_000_000
VISION_POSITION_ESTIMATE = 102


def in_child(fn: Callable[..., T], *args: Any) -> Any:
    """A Future of fn(*args) run in a fresh process (spawned: no state of this one)."""
    pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"))
    fut = pool.submit(fn, *args)
    pool.shutdown(wait=False)
    return fut


def _udp(bind: bool = True) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    if bind:
        s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _drain(s: socket.socket, out: list[bytes]) -> None:
    while True:
        try:
            out.append(s.recv(65536))
        except (BlockingIOError, InterruptedError):
            return


def udp_receive_drops(ports: set[int]) -> dict[int, int]:
    """The kernel's receive drops (a full socket buffer) of the UDP sockets bound to `ports`
    on 127.0.0.1, by port, from /proc/net/udp ({} where it cannot be read)."""
    try:
        lines = Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return {}
    out: dict[int, int] = {}
    for line in lines:
        f = line.split()
        port = int(f[1].split(":")[1], 16)
        if port in ports:
            out[port] = int(f[-1])
    return out


def vehicles_beside_junk(
    emu: EmulatorConfig, port: int, duration_s: float, junk_sources: int
) -> dict[str, Any]:
    """Every emulated system sends from its own UDP socket (frames split by system id) to
    127.0.0.1:port in real time; first, `junk_sources` other sockets send one junk byte
    each. Returns what came back: per system id the (t_us, x, y) of each
    VISION_POSITION_ESTIMATE and the datagrams the kernel dropped at its socket (a full
    receive buffer, counted by the kernel), frames of other messages, and the junk
    sockets' datagrams."""
    swarm = Swarm(emu, signing_t0_unix_ns=time.time_ns())
    dest = ("127.0.0.1", port)
    junk = [_udp() for _ in range(junk_sources)]
    for j in junk:
        j.sendto(b"\x00", dest)
    socks: dict[int, socket.socket] = {}
    sel = selectors.DefaultSelector()
    got: dict[int, list[tuple[int, float, float]]] = defaultdict(list)
    other: dict[int, int] = defaultdict(int)

    def sock(system_id: int) -> socket.socket:
        if system_id not in socks:
            socks[system_id] = _udp()
            sel.register(socks[system_id], selectors.EVENT_READ, system_id)
        return socks[system_id]

    def receive(timeout_s: float) -> None:
        for key, _ in sel.select(max(timeout_s, 0.0)):
            buf: list[bytes] = []
            _drain(key.fileobj, buf)  # type: ignore[arg-type]
            for data in buf:
                for f in frames(data):
                    if f.msg_id == VISION_POSITION_ESTIMATE:
                        t_us, x, y = struct.unpack_from("<Qff", f.payload)
                        got[key.data].append((t_us, x, y))
                    else:
                        other[key.data] += 1

    t0 = time.monotonic_ns()
    sent = 0
    for dg in swarm.datagrams(duration_s, t0_ns=t0):
        while (wait := dg.t_ns - time.monotonic_ns()) > 0:
            receive(wait / NS)
        by_system: dict[int, list[bytes]] = defaultdict(list)
        for f in frames(dg.data):
            by_system[f.system_id].append(f.raw)
        for sid, raws in by_system.items():
            sock(sid).sendto(b"".join(raws), dest)
            sent += 1
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        receive(0.05)
    junk_back: list[bytes] = []
    for j in junk:
        _drain(j, junk_back)
        j.close()
    port_of = {sid: s.getsockname()[1] for sid, s in socks.items()}
    drops = udp_receive_drops(set(port_of.values()))
    for s in socks.values():
        s.close()
    return {
        "estimates": dict(got),
        "receive_drops": {sid: drops.get(port, 0) for sid, port in port_of.items()},
        "other_frames": dict(other),
        "junk_datagrams_back": len(junk_back),
        "junk_bytes_back": sum(len(b) for b in junk_back),
        "datagrams_sent": sent,
        "ranges_sent": swarm.stats.ranges,
    }


def flood(
    port: int, duration_s: float, kind: str, rate_mbit: float, sources: int, seed: int
) -> dict[str, Any]:
    """Datagrams of 1472 bytes to 127.0.0.1:port from `sources` sockets in turn, paced to
    rate_mbit (0: as fast as this process can). kind "random": random bytes, new each
    time; "fake_headers": 0xFE bytes, every one the header of a 254-byte known message;
    "valid_frames": CRC-valid HEARTBEATs of system 99 (70 per datagram)."""
    rng = np.random.default_rng(seed)
    dest = ("127.0.0.1", port)
    socks = [_udp() for _ in range(sources)]
    if kind == "random":
        pool = [rng.bytes(1472) for _ in range(256)]
    elif kind == "valid_frames":
        pool = [_heartbeats(99, 70)]
    else:
        pool = [b"\xfe" * 1472]
    per_ms = rate_mbit * 1e6 / 8 / len(pool[0]) / 1000 if rate_mbit > 0 else float("inf")
    sent = failed = 0
    t0 = time.monotonic()
    budget = 0.0
    last = t0
    while (now := time.monotonic()) - t0 < duration_s:
        budget = min(budget + (now - last) * 1000 * per_ms, 64.0)
        last = now
        if budget < 1:
            time.sleep(0.0005)
            continue
        for _ in range(int(budget)):
            try:
                socks[sent % sources].sendto(pool[sent % len(pool)], dest)
                sent += 1
            except (BlockingIOError, OSError):
                failed += 1
            budget -= 1
    took = time.monotonic() - t0
    for s in socks:
        s.close()
    size = len(pool[0])
    return {
        "datagrams": sent,
        "frames": sent * (70 if kind == "valid_frames" else 0),
        "bytes": sent * size,
        "seconds": took,
        "mbit_s": sent * size * 8 / took / 1e6,
        "send_failed": failed,
    }


def _heartbeats(system_id: int, n: int) -> bytes:
    from bridges.mavlink import dialect, packer

    d = dialect()
    mav = packer(system_id)
    out = []
    for _ in range(n):
        msg = d.MAVLink_heartbeat_message(
            d.MAV_TYPE_GROUND_ROVER, d.MAV_AUTOPILOT_GENERIC, 0, 0, d.MAV_STATE_ACTIVE, 3
        )
        out.append(msg.pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return b"".join(out)


def silent_tcp_vehicles(emu: EmulatorConfig, port: int, duration_s: float) -> dict[str, Any]:
    """The swarm's frames over one TCP connection to 127.0.0.1:port in real time, from a
    client whose receive buffer is 4 KB (MSS 536 B) and that never reads."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_MAXSEG, 536)  # a radio modem's segments
    s.connect(("127.0.0.1", port))
    swarm = Swarm(emu, signing_t0_unix_ns=time.time_ns())
    t0 = time.monotonic_ns()
    sent = 0
    for dg in swarm.datagrams(duration_s, t0_ns=t0):
        wait = dg.t_ns - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait / NS)
        s.sendall(dg.data)
        sent += len(dg.data)
    time.sleep(0.5)
    s.close()
    return {"bytes_sent": sent, "frames_sent": swarm.stats.frames}


def splitting_tcp_clients(port: int, frames_each: int, seed: int) -> dict[str, Any]:
    """Two TCP clients (systems 2 and 3) each send frames_each DCL_RANGE frames, every
    frame cut at a random boundary and the pieces of both clients interleaved."""
    from bridges.mavlink import packer

    rng = np.random.default_rng(seed)
    clients = []
    for sid, target in ((2, 3), (3, 2)):
        mav = packer(sid)
        fs = []
        for k in range(frames_each):
            fs.append(mav.dcl_range_encode(k, 1.0 + 0.001 * k, 0.01, target, 1).pack(mav))
            mav.seq = (mav.seq + 1) & 0xFF
        c = socket.create_connection(("127.0.0.1", port))
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        clients.append((c, fs))
    for k in range(frames_each):
        parts = []
        for c, fs in clients:
            cut = int(rng.integers(1, len(fs[k])))
            parts.append((c, fs[k][:cut], fs[k][cut:]))
        for c, head, _ in parts:
            c.sendall(head)
        time.sleep(0.0005)
        for c, _, tail in parts:
            c.sendall(tail)
        time.sleep(0.0005)
    time.sleep(0.5)
    for c, _ in clients:
        c.close()
    return {"frames_sent": 2 * frames_each}


def identity_attacker(port: int, duration_s: float, spoof_robot: int) -> dict[str, int]:
    """Every 0.1 s for duration_s: a HEARTBEAT and a DCL_RANGE from system 0 and from 255
    (broadcast, the ground station's id), a DCL_GROUND_TRUTH for spoof_robot at 1e19 m from
    vehicle 7 (not the truth source), and a HEARTBEAT alone from vehicle 77."""
    from bridges.mavlink import dialect, packer

    d = dialect()
    s = _udp()
    dest = ("127.0.0.1", port)
    mavs = {sid: packer(sid) for sid in (0, 255, 7, 77)}

    def pack(sid: int, msg: Any) -> bytes:
        buf: bytes = msg.pack(mavs[sid])
        mavs[sid].seq = (mavs[sid].seq + 1) & 0xFF
        return buf

    def heartbeat() -> Any:
        return d.MAVLink_heartbeat_message(
            d.MAV_TYPE_GROUND_ROVER, d.MAV_AUTOPILOT_GENERIC, 0, 0, d.MAV_STATE_ACTIVE, 3
        )

    sent: dict[str, int] = defaultdict(int)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < duration_s:
        for sid in (0, 255):
            rng = d.MAVLink_dcl_range_message(k, 0.3, 0.01, 1, d.DCL_RANGE_SENSOR_UWB)
            s.sendto(pack(sid, heartbeat()) + pack(sid, rng), dest)
            sent[f"from_{sid}"] += 2
        truth = d.MAVLink_dcl_ground_truth_message(k, 1e19, -1e19, 0.0, spoof_robot)
        s.sendto(pack(7, truth), dest)
        sent["spoofed_truth"] += 1
        s.sendto(pack(77, heartbeat()), dest)
        sent["heartbeat_only"] += 1
        k += 1
        time.sleep(0.1)
    s.close()
    return dict(sent)
