"""The downlink at the tick: each tick's own frame, stamped with its own time, even when the
event loop sends it after the next tick has landed (a loaded machine)."""

import asyncio

import numpy as np
from pymavlink.dialects.v20 import common

from bridges.downlink import Downlink
from bridges.ingest import Ingest
from bridges.mavlink import packer
from dcl_gcs.app.autopilot_stream import AutopilotStream
from dcl_gcs.events import Estimate
from dcl_gcs.frame import FrameSpec, SwarmFrame
from dcl_gcs.scenario import make_scenario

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
    framed = []
    for est in estimates:  # the engine thread, twice, before the loop gets to send
        stream.on_tick(est, {}, ingest.routes(est.t_ns), 0)
        framed.append(stream.latest)
    assert not np.allclose(framed[0].ned_m[4], framed[1].ned_m[4])
    loop.run_until_complete(asyncio.sleep(0))
    loop.close()
    mav = common.MAVLink(None, 1, 1)
    got: dict[int, list[tuple[int, float, float]]] = {}
    for _, peer, frame in sent:
        msg = mav.parse_buffer(frame)[0]
        if msg.get_type() == "VISION_POSITION_ESTIMATE":
            got.setdefault(peer[1] - 14550, []).append((msg.usec, msg.x, msg.y))
    assert sorted(got) == list(ids)
    for rid, fixes in got.items():
        k = framed[0].robot_ids.index(rid)
        assert [usec for usec, _, _ in fixes] == [1_000_000, 2_000_000]  # both ticks, in order
        for (_, x, y), f in zip(fixes, framed, strict=True):  # each its own tick's position
            assert np.allclose((x, y), f.ned_m[k, :2], atol=1e-5)
