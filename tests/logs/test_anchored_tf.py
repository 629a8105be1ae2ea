"""A recording made with anchors places the swarm in its anchored NED frame on /tf: read
back with the official reader, the transform maps each anchor's estimate onto its known
position."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from dcl_gcs.events import Estimate
from dcl_gcs.frame import Anchor, FrameSpec, SwarmFrame
from logs.recorder import Recorder


def _matrix(q: dict) -> np.ndarray:
    w, x, y, z = q["w"], q["x"], q["y"], q["z"]
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_recorded_tf_is_the_anchored_frame(tmp_path: Path) -> None:
    truth = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [2.0, 2.0]])
    a = -1.1
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    # the engine frame: turned, shifted, mirrored
    pos = (truth + np.array([5.0, -1.0])) @ rot.T @ np.diag([1.0, -1.0])
    spec = FrameSpec(anchors=tuple(Anchor(r, *truth[r - 1]) for r in (1, 2, 3)))
    path = tmp_path / "anchored.mcap"
    rec = Recorder(path, {}, 0, SwarmFrame(spec))
    for k in range(3):
        rec.estimate(Estimate(k * 10**8, k, "x", (1, 2, 3, 4), pos, 1, 0.0, 3))
    rec.close()
    with path.open("rb") as f:
        tfs = [
            json.loads(m.data) for _s, ch, m in make_reader(f).iter_messages() if ch.topic == "/tf"
        ]
    assert len(tfs) == 3
    tf = tfs[-1]
    t = tf["translation"]
    world = np.column_stack([pos, np.zeros(4)]) @ _matrix(tf["rotation"]).T + [
        t["x"],
        t["y"],
        t["z"],
    ]
    assert np.allclose(world[:, :2], truth, atol=1e-9)
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("world", "swarm")
