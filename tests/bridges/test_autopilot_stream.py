"""The autopilot stream's pieces that need no link: fixes from a framed estimate, its rate."""

from __future__ import annotations

import asyncio
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common

from bridges.autopilot import Fix
from bridges.autopilot_stream import MAX_RATE_HZ, AutopilotStream, fixes_of
from bridges.downlink import Downlink
from bridges.ingest import Ingest
from bridges.mavlink import packer
from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate
from dcl_gcs.frame import FramedEstimate, FrameSpec, SwarmFrame
from dcl_gcs.scenario import make_scenario


def test_each_robot_gets_its_own_fix_with_its_std_and_the_frame_counter() -> None:
    ned = np.array([[1.0, 2.0, -0.5], [3.0, 4.0, 0.0]])
    framed = FramedEstimate(0, (7, 9), ned, np.array([0.1, np.inf]), 3, "anchors", True)
    fixes = fixes_of(framed, ned)
    assert fixes[7] == Fix(1.0, 2.0, -0.5, 0.1, 3)
    assert fixes[9].std_m == float("inf") and fixes[9].reset_counter == 3
    no_std = FramedEstimate(0, (7,), ned[:1], None, 0, "convention", False)
    assert fixes_of(no_std, ned[:1])[7].std_m is None


def test_a_rate_beyond_what_autopilots_fuse_is_refused() -> None:
    loop = asyncio.new_event_loop()
    try:
        parts: Any = None  # the check comes before any part is used
        with pytest.raises(ConfigError, match="downlink rate"):
            AutopilotStream(parts, parts, lambda frames: None, loop, rate_hz=MAX_RATE_HZ + 1)
    finally:
        loop.close()


# -- at the tick: each tick's own frame, even when the loop sends it late ------------------
S = 1_000_000_000


def _heartbeat(system_id: int) -> bytes:
    mav = packer(system_id, 1, None, 0, 10_000)
    return mav.heartbeat_encode(10, 0, 0, 0, 4, 3).pack(mav)


def test_two_ticks_before_the_loop_runs_each_send_their_own_frame() -> None:
    truth = make_scenario("lattice", 9, emitter=None).truth_m * 10.0
    ids = tuple(range(1, 10))
    ingest = Ingest()
    for rid in ids:
        ingest.feed(_heartbeat(rid), 0, "udpin:a", ("10.0.0.1", 14550 + rid))
    sent: list[tuple[str, object, bytes]] = []
    loop = asyncio.new_event_loop()
    stream = AutopilotStream(Downlink(ingest), SwarmFrame(FrameSpec()), sent.extend, loop)
    moved = truth.copy()
    moved[4] += (0.3, 0.0)  # robot 5 drove 0.3 m between the ticks
    estimates = [
        Estimate(k * S, k, "test", ids, pos, 20, 0.0, 0) for k, pos in ((1, truth), (2, moved))
    ]
    framed: list[FramedEstimate] = []
    for est in estimates:  # the engine thread, twice, before the loop gets to send
        stream.on_tick(est, {}, ingest.routes(est.t_ns), 0)
        assert stream.latest is not None
        framed.append(stream.latest)
    assert not np.allclose(framed[0].ned_m[4], framed[1].ned_m[4])
    loop.run_until_complete(asyncio.sleep(0))
    loop.close()
    mav = common.MAVLink(None, 1, 1)
    got: dict[int, list[tuple[int, float, float]]] = {}
    for _, peer, frame in sent:
        assert isinstance(peer, tuple)  # a UDP peer: (host, port)
        msg = mav.parse_buffer(frame)[0]
        if msg.get_type() == "VISION_POSITION_ESTIMATE":
            got.setdefault(peer[1] - 14550, []).append((msg.usec, msg.x, msg.y))
    assert sorted(got) == list(ids)
    for rid, fixes in got.items():
        k = framed[0].robot_ids.index(rid)
        assert [usec for usec, _, _ in fixes] == [1_000_000, 2_000_000]  # both ticks, in order
        for (_, x, y), f in zip(fixes, framed, strict=True):  # each its own tick's position
            assert np.allclose((x, y), f.ned_m[k, :2], atol=1e-5)
