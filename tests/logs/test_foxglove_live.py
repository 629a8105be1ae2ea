"""The live Foxglove server, tested with a real WebSocket client speaking the Foxglove
protocol: serverInfo and advertise arrive, a subscription gets /scene messages."""

from __future__ import annotations

import asyncio
import json
import struct

import numpy as np
import websockets
from websockets.typing import Subprotocol

from dcl_gcs.events import Estimate, RangeReport, TruthSample
from logs import schemas as s
from logs.foxglove_live import FoxgloveLive

T0 = 1_700_000_000_000_000_000


def estimate(t_ns: int) -> Estimate:
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return Estimate(t_ns, 1, "dcl-sparse", (1, 2, 3), pos, 20, 0.0, 2, t_ns - 1, (1,))


async def client(port: int, live: FoxgloveLive) -> tuple[dict, dict, bytes]:
    """Connect, read serverInfo and the advertised channels, subscribe to /scene, and
    return (serverInfo, advertised /scene channel, first message data frame)."""
    uri = f"ws://127.0.0.1:{port}"
    async with websockets.connect(uri, subprotocols=[Subprotocol("foxglove.sdk.v1")]) as ws:
        info, channels = None, {}
        while info is None or s.SCENE not in channels:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
            if msg["op"] == "serverInfo":
                info = msg
            elif msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        scene = channels[s.SCENE]
        await ws.send(
            json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": scene["id"]}]})
        )
        t = T0
        for k in range(200):  # the subscription takes effect a moment after it is sent
            live.estimate(estimate(t + k))
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.05)
            except TimeoutError:
                continue
            if isinstance(frame, bytes) and frame[0] == 0x01:
                return info, scene, frame
        raise AssertionError("no /scene message after subscribing")


def test_a_foxglove_client_receives_live_scene_messages():
    live = FoxgloveLive(port=0)
    try:
        live.event(RangeReport(T0, 1, 2, 1.0, 0.01, "udp:1"))
        for rid, (x, y) in {1: (0.0, 0.0), 2: (1.0, 0.0), 3: (0.0, 1.0)}.items():
            live.event(TruthSample(T0, rid, x, y))
        info, scene, frame = asyncio.run(client(live.port, live))
    finally:
        live.close()
    assert info["name"] == "dcl-gcs"
    assert scene["schemaName"] == "foxglove.SceneUpdate" and scene["encoding"] == "json"
    sub_id, _t = struct.unpack_from("<IQ", frame, 1)
    assert sub_id == 7
    msg = json.loads(frame[13:])
    entities = {e["id"]: e for e in msg["entities"]}
    assert set(entities) == {"robots", "graph", "truth"}
    assert entities["graph"]["lines"][0]["indices"] == [0, 1]
