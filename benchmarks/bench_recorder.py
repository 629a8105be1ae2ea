"""The recorder's cost on the ingest path, and how fast a recorded session reads back.

1. Reference: bare pymavlink `parse_buffer` on typical frames (common dialect: HEARTBEAT,
   DISTANCE_SENSOR, ATTITUDE, SYS_STATUS), one call per frame as the bridge parses a datagram.
2. Recorder: per received frame, `raw_frame` + `event(RangeReport)` (two MCAP messages),
   including the flush thread, compression and `close()`.
   Ratio "recorder cost / ingest cost" = recorder time per frame / parse time per frame.
3. Read-back: `iter_session_events` over a recorded 25-robot, 10 Hz session (each robot
   ranges to the 24 others each tick: 6,000 frames/s), as x real time (the reading part of
   replay, before bridge decoding and the engine).

Run: .venv/bin/python benchmarks/bench_recorder.py [--frames 20000] [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")


def typical_frames(n: int) -> list[bytes]:
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None, srcSystem=7, srcComponent=1)
    msgs = [
        common.MAVLink_heartbeat_message(10, 8, 0, 0, 4, 3),
        common.MAVLink_distance_sensor_message(123456, 10, 4000, 137, 0, 3, 0, 0),
        common.MAVLink_attitude_message(123456, 0.1, -0.2, 1.5, 0.01, 0.02, 0.03),
        common.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0),
    ]
    frames = []
    for k in range(n):
        m = msgs[k % len(msgs)]
        mav.seq = k % 256
        frames.append(bytes(m.pack(mav)))
    return frames


def bench_parse(frames: list[bytes]) -> float:
    """Seconds per frame of bare parse_buffer."""
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None, 255, 0)
    mav.robust_parsing = True
    t0 = time.perf_counter()
    got = 0
    for f in frames:
        out = mav.parse_buffer(f)
        got += len(out) if out else 0
    dt = time.perf_counter() - t0
    if got != len(frames):
        raise RuntimeError(f"parsed {got} of {len(frames)} frames")
    return dt / len(frames)


def bench_record(frames: list[bytes], directory: Path) -> tuple[float, int]:
    """Seconds per frame of raw_frame + event(RangeReport); and the file size."""
    from dcl_gcs.events import RangeReport
    from logs.recorder import Recorder

    path = directory / "bench.mcap"
    reports = [
        RangeReport(
            1_700_000_000_000_000_000 + k,
            1 + k % 25,
            1 + (k + 7) % 25,
            0.1 + 1e-5 * k,
            0.02,
            "udp:14550",
        )
        for k in range(len(frames))
    ]
    t0 = time.perf_counter()
    rec = Recorder(path, {"config": {"method": "dcl-sparse"}})
    for f, r in zip(frames, reports, strict=True):
        rec.raw_frame(r.t_ns, "udp:14550", f)
        rec.event(r)
    rec.close()
    dt = time.perf_counter() - t0
    if not rec.health.ok or rec.health.messages != 2 * len(frames):
        raise RuntimeError(f"recorder unhealthy: {rec.health}")
    return dt / len(frames), path.stat().st_size


def bench_read(seconds: float, directory: Path) -> dict[str, float]:
    """Record a 25-robot 10 Hz session (synthetic frames) and time reading it back."""
    import numpy as np

    from dcl_gcs.events import Estimate, RangeReport
    from logs.recorder import Recorder
    from logs.replay_source import iter_session_events

    frames = typical_frames(600)
    path = directory / "session25.mcap"
    rng = np.random.default_rng(0)
    ticks = int(seconds * 10)
    ids = tuple(range(1, 26))
    with Recorder(path, {}) as rec:
        for k in range(ticks):
            t = 1_700_000_000_000_000_000 + k * 100_000_000
            e = 0
            for a in ids:
                for b in ids:
                    if a != b:
                        rec.raw_frame(t + e, "udp:14550", frames[e])
                        rec.event(RangeReport(t + e, a, b, 0.5, 0.02, "udp:14550"))
                        e += 1
            rec.tick(t + 50_000_000, 20)
            rec.estimate(
                Estimate(
                    t + 50_000_000,
                    k + 1,
                    "dcl-sparse",
                    ids,
                    rng.uniform(size=(25, 2)),
                    20 * k,
                    0.0,
                    300,
                )
            )
    t0 = time.perf_counter()
    n = sum(1 for _ in iter_session_events(path))
    dt = time.perf_counter() - t0
    return {
        "session_s": seconds,
        "events": n,
        "read_s": dt,
        "x_real_time": seconds / dt,
        "file_mb": path.stat().st_size / 1e6,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20_000)
    ap.add_argument("--seconds", type=float, default=10.0, help="length of the read-back session")
    args = ap.parse_args()
    frames = typical_frames(args.frames)
    parse_s = min(bench_parse(frames) for _ in range(3))
    with tempfile.TemporaryDirectory() as d:
        rec_s, size = min(bench_record(frames, Path(d)) for _ in range(3))
        read = bench_read(args.seconds, Path(d))
    out = {
        "frames": args.frames,
        "parse_frames_per_s": 1 / parse_s,
        "recorder_frames_per_s": 1 / rec_s,
        "recorder_messages_per_s": 2 / rec_s,
        "recorder_bytes_per_frame": size / args.frames,
        "ratio_recorder_over_ingest": rec_s / parse_s,
        "read_back": read,
    }
    print(f"pymavlink parse_buffer     {out['parse_frames_per_s']:>10,.0f} frames/s  (reference)")
    print(
        f"recorder raw+range         {out['recorder_frames_per_s']:>10,.0f} frames/s  = {out['recorder_messages_per_s']:,.0f} messages/s, {out['recorder_bytes_per_frame']:.1f} B/frame on disk"
    )
    print(f"recorder cost / ingest     {out['ratio_recorder_over_ingest']:>10.1%}")
    print(
        f"read-back 25 robots 10 Hz  {read['events']:,} events of {read['session_s']:.0f} s in {read['read_s']:.2f} s = {read['x_real_time']:.1f}x real time ({read['file_mb']:.1f} MB)"
    )
    res = Path(__file__).parent / "results"
    res.mkdir(exist_ok=True)
    (res / "bench_recorder.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
