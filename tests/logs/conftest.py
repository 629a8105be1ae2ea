from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dcl_gcs.events import Estimate, RangeReport, TruthSample, VehicleSeen
from logs.recorder import Recorder


def make_estimate(rng: np.random.Generator, t_ns: int, tick: int, n: int = 5) -> Estimate:
    return Estimate(
        t_ns=t_ns,
        tick=tick,
        method="dcl-sparse",
        robot_ids=tuple(range(1, n + 1)),
        position_m=rng.normal(size=(n, 2)),
        iterations=20 * tick,
        residual_m=float(rng.uniform()),
        n_edges=n,
        newest_report_ns=t_ns - 1,
        uav_ids=(1,),
    )


def record_small_session(path: Path, seed: int = 0, frames: int = 200) -> dict[str, int]:
    """A session with every channel: arbitrary bytes as raw frames and domain events."""
    rng = np.random.default_rng(seed)
    counts = dict.fromkeys(
        [
            "/mavlink/raw",
            "/ranges",
            "/vehicles",
            "/truth",
            "/ticks",
            "/control",
            "/estimates",
            "/scene",
            "/tf",
            "/stats",
        ],
        0,
    )
    with Recorder(path, {"config": {"method": "dcl-sparse", "radius_m": "0.4"}}) as rec:
        rec.control(0, "reconfigure", {"method": "dcl-sparse", "alpha": 0.5})
        counts["/control"] += 1
        for rid in range(1, 6):
            rec.event(VehicleSeen(1, rid, rid == 1, "udp:1"))
            rec.event(TruthSample(2, rid, float(rid), 0.5))
            counts["/vehicles"] += 1
            counts["/truth"] += 1
        for k in range(frames):
            t = 1_000 + k * 1_000_000
            rec.raw_frame(t, "udp:1", rng.bytes(int(rng.integers(12, 60))))
            rec.event(
                RangeReport(t, 1 + k % 5, 1 + (k + 1) % 5, float(rng.uniform(0, 1)), 0.01, "udp:1")
            )
            counts["/mavlink/raw"] += 1
            counts["/ranges"] += 1
            if k % 20 == 19:
                rec.tick(t + 1, 20)
                rec.estimate(make_estimate(rng, t + 1, k // 20 + 1))
                rec.stats(t + 2, {"links": {"udp:1": {"packets": k + 1, "lost": 0}}})
                counts["/ticks"] += 1
                counts["/estimates"] += 1
                counts["/scene"] += 1
                counts["/tf"] += 1
                counts["/stats"] += 1
                rec.flush()  # one chunk per tick, as the 1 s flush does in a live session
    return counts


@pytest.fixture
def small_session(tmp_path: Path) -> tuple[Path, dict[str, int]]:
    path = tmp_path / "small.mcap"
    return path, record_small_session(path)
