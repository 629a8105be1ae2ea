"""Ingest throughput: datagram bytes to RangeReports (with stats) vs bare pymavlink
`parse_buffer` on the same datagrams, in the same run; then the scanner under attack:
seconds per datagram of MTU-size datagrams made of fake frame headers, as a ratio to random
noise of the same size measured in the same run (issue 11: 33x before the bound; the bound
holds it to about 2x), and how a flooding source shares a FairQueue with an honest one.

    .venv/bin/python benchmarks/bench_ingest.py [--robots 100] [--seconds 3] [--signed]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bridges.emulator import EmulatorConfig, Swarm
from bridges.fair_queue import FairQueue
from bridges.ingest import Ingest, IngestConfig
from bridges.mavlink import dialect

MTU = 1472


def attack_datagrams() -> dict[str, bytes]:
    """MTU-size datagrams of fake headers: the costliest patterns for a frame scanner."""
    hb_v1 = bytes([0xFE, 0x09, 0, 1, 1, 0]) + bytes(11)  # a v1 HEARTBEAT with a bad CRC
    v2 = bytes([0xFD, 0xFF, 0, 0, 0, 1, 1, 0x6C, 0, 0])  # v2, 255-byte LOCAL_POSITION_NED
    return {
        "0xFE x MTU (each byte a 254-byte v1 frame)": b"\xfe" * MTU,
        "v1 HEARTBEAT headers, bad CRC": (hb_v1 * (MTU // len(hb_v1) + 1))[:MTU],
        "v2 headers every 10 bytes": (v2 * (MTU // len(v2) + 1))[:MTU],
        "0xFD 0x01 pairs": b"\xfd\x01" * (MTU // 2),
    }


def scanner_ratios(n: int, repeat: int) -> tuple[float, dict[str, float]]:
    """(seconds per noise datagram, {attack: its cost / noise's}) through Ingest.feed."""
    rng = np.random.default_rng(0)
    noise = [rng.bytes(MTU) for _ in range(n)]

    def cost(dgs: list[bytes]) -> float:
        best = float("inf")
        for _ in range(repeat):
            ing = Ingest()
            t0 = time.perf_counter()
            for dg in dgs:
                ing.feed(dg, 0, "udp")
            best = min(best, time.perf_counter() - t0)
        return best / len(dgs)

    base = cost(noise)
    return base, {name: cost([dg] * n) / base for name, dg in attack_datagrams().items()}


def fair_share(rounds: int = 20_000) -> tuple[int, int, int]:
    """(honest sent, honest lost, flood lost): per round the flood offers 100 items, the
    honest source 1, the engine takes 10."""
    q: FairQueue[int] = FairQueue(per_source_cap=256)
    for r in range(rounds):
        for k in range(100):
            q.put("flood", k)
        q.put("honest", r)
        q.get_batch(10, 0.0)
    d = q.drops()
    return rounds, d.get("honest", 0), d.get("flood", 0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--robots", type=int, default=100)
    p.add_argument("--seconds", type=float, default=3.0, help="emulated seconds of traffic")
    p.add_argument("--signed", action="store_true")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    key = bytes(range(32)) if a.signed else None
    cfg = EmulatorConfig(formation="random", robots=a.robots, radius_m=0.2, seed=0, signing_key=key)
    sw = Swarm(cfg)
    dgs = [(d.t_ns, d.data) for d in sw.datagrams(a.seconds)]
    d = dialect()

    def bare() -> int:
        mav = d.MAVLink(None, 255, 0)
        mav.robust_parsing = True
        if key is not None:
            mav.signing.secret_key = key
        n = 0
        for _, data in dgs:
            n += len(mav.parse_buffer(data) or ())
        return n

    def ours() -> int:
        ing = Ingest(IngestConfig(signing_key=key))
        n = 0
        for t, data in dgs:
            n += len(ing.feed(data, t, "udp").events)
        ing.stats(dgs[-1][0])
        return n

    best = {"bare": float("inf"), "ingest": float("inf")}
    for _ in range(a.repeat):
        for name, fn in (("bare", bare), ("ingest", ours)):
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    n_frames = bare()
    fps = {k: n_frames / v for k, v in best.items()}
    print(
        f"{len(dgs)} datagrams, {n_frames} frames ({'signed' if key else 'unsigned'}), "
        f"{a.robots} robots; best of {a.repeat}"
    )
    print(f"bare pymavlink parse_buffer: {fps['bare']:>10,.0f} frames/s")
    print(f"bridges Ingest.feed:         {fps['ingest']:>10,.0f} frames/s  (events + stats)")
    print(f"ratio ingest / bare: {fps['ingest'] / fps['bare']:.2f}  (issue asks >= 0.70)")
    base, ratios = scanner_ratios(3000, a.repeat)
    print(f"scanner: random noise, {MTU}-byte datagrams: {base * 1e6:.1f} us each")
    for name, r in ratios.items():
        print(f"  {name:<44} {r:5.2f}x noise  (issue asks about 2x; 33x before)")
    sent, lost, flood = fair_share()
    print(
        f"fair share: honest source lost {lost} of {sent} ({100 * lost / sent:.2f}%) "
        f"while a flood offered 10x the engine's rate and lost {flood:,}"
    )


if __name__ == "__main__":
    main()
