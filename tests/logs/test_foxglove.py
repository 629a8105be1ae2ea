"""The Foxglove scene: what the 3D panel shows, and every message valid against the JSON
schemas `@foxglove/schemas` (npm) publishes."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from bridges.emulator import EmulatorConfig
from dcl_gcs.app.synthetic import run_synthetic
from dcl_gcs.events import Estimate
from logs import foxglove
from logs import schemas as s
from logs.scan import McapScan
from tests.logs.js_tools import JS, node_for


@pytest.fixture(scope="module")
def official() -> dict[str, dict]:
    """name -> the JSON schema published by @foxglove/schemas."""
    node = node_for("@foxglove/schemas")
    out = subprocess.run(
        [node, str(JS / "dump_schemas.js")], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def check(official: dict[str, dict], name: str, message: dict) -> None:
    jsonschema.validate(message, official[name])
    ours = dict(foxglove.CHANNELS.values())[name]
    jsonschema.validate(message, ours)


@pytest.fixture(scope="module")
def live(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fox") / "session.mcap"
    run_synthetic(EmulatorConfig(robots=9, uavs=1, seed=4), 3.0, record_to=path)
    return path


def recorded(path: Path, topic: str) -> list[tuple[str, dict]]:
    return [(m.schema_name, json.loads(m.data)) for m in McapScan(path).messages([topic])]


def test_every_recorded_scene_and_transform_is_valid(official, live):
    scenes = recorded(live, s.SCENE)
    transforms = recorded(live, s.TRANSFORMS)
    assert len(scenes) > 10 and len(transforms) == len(scenes)
    for name, msg in scenes + transforms:
        check(official, name, msg)


def test_the_live_scene_shows_robots_graph_and_truth(live):
    _, last = recorded(live, s.SCENE)[-1]
    entities = {e["id"]: e for e in last["entities"]}
    # the engine reports each robot's std: its 2-sigma ellipse is drawn too
    assert set(entities) == {"robots", "graph", "truth", "uncertainty"}
    robots = entities["robots"]
    assert len(robots["cubes"]) == 1 and len(robots["spheres"]) == 8  # one UAV, 8 UGVs
    labels = sorted(t["text"] for t in robots["texts"])
    assert sum(label.startswith("UAV ") for label in labels) == 1 and len(labels) == 9
    (line,) = entities["graph"]["lines"]
    assert line["type"] == 2 and len(line["points"]) == 9
    assert len(line["indices"]) >= 2 * 8  # a connected graph of 9 has 8 edges or more
    assert len(entities["truth"]["spheres"]) == 9
    assert {e["frame_id"] for e in entities.values()} == {foxglove.FRAME_ID}
    _, tf = recorded(live, s.TRANSFORMS)[-1]
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("world", foxglove.FRAME_ID)


def estimate(n: int = 4) -> Estimate:
    rng = np.random.default_rng(0)
    return Estimate(
        t_ns=1_700_000_000_123_456_789,
        tick=3,
        method="dcl-sparse",
        robot_ids=tuple(range(1, n + 1)),
        position_m=rng.uniform(size=(n, 2)),
        iterations=60,
        residual_m=0.01,
        n_edges=3,
        newest_report_ns=1,
        uav_ids=(1,),
    )


@pytest.mark.parametrize("std", [np.array([0.01, 0.02, 0.03, np.nan]), np.full((4, 2), 0.05)])
def test_uncertainty_ellipses_when_std_is_given(official, std):
    est = estimate()
    edges = {(1, 2): est.t_ns, (2, 3): est.t_ns - 10, (3, 4): 0}  # (3, 4) is stale
    truth = {1: (0.0, 0.0), 2: (1.0, 0.0), 3: (0.0, 1.0)}
    msg = foxglove.scene_update(est, edges, truth, std)
    check(official, "foxglove.SceneUpdate", msg)
    entities = {e["id"]: e for e in msg["entities"]}
    ellipses = entities["uncertainty"]["cylinders"]
    finite = np.isfinite(std.reshape(4, -1)).all(axis=1)
    assert len(ellipses) == int(finite.sum())
    first = ellipses[0]["size"]
    sx, sy = np.broadcast_to(std.reshape(4, -1)[0], (2,))
    assert (first["x"], first["y"]) == pytest.approx((4 * sx, 4 * sy))
    assert entities["graph"]["lines"][0]["indices"] == [0, 1, 1, 2]  # two fresh edges
    assert len(entities["truth"]["spheres"]) == 3
    assert entities["robots"]["timestamp"] == {"sec": 1_700_000_000, "nsec": 123_456_789}


def test_no_truth_no_std_no_edges_still_valid(official):
    msg = foxglove.scene_update(estimate())
    check(official, "foxglove.SceneUpdate", msg)
    assert [e["id"] for e in msg["entities"]] == ["robots", "graph"]
    check(official, "foxglove.FrameTransform", foxglove.frame_transform(5))


def test_the_transform_places_the_swarm_in_its_anchored_frame():
    """/tf with a SwarmFrame: the transform maps each robot's estimate onto its anchor."""
    import json as _json
    import math as _math

    import numpy as _np

    from dcl_gcs.events import Estimate as _Estimate
    from dcl_gcs.frame import Anchor, FrameSpec, SwarmFrame
    from logs.foxglove import SceneState

    a = 0.7
    rot = _np.array([[_math.cos(a), -_math.sin(a)], [_math.sin(a), _math.cos(a)]])
    truth = _np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    pos = (truth - [1.0, 2.0]) @ rot  # the engine's frame: turned by -a and shifted
    est = _Estimate(5, 1, "x", (1, 2, 3), pos, 1, 0.0, 2)
    spec = FrameSpec(anchors=tuple(Anchor(r, *truth[r - 1]) for r in (1, 2, 3)))
    msgs = dict(SceneState(SwarmFrame(spec)).messages(est))
    tf = _json.loads(msgs["/tf"])
    q, t = tf["rotation"], tf["translation"]
    w, x, y, z = q["w"], q["x"], q["y"], q["z"]
    m = _np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    world = _np.column_stack([pos, _np.zeros(3)]) @ m.T + [t["x"], t["y"], t["z"]]
    assert _np.allclose(world[:, :2], truth, atol=1e-9)


def test_ranges_noted_as_arrays_give_the_pairs_newest_times_as_noting_each_would():
    rng = np.random.default_rng(4)
    lazy, eager = foxglove.SceneState(), {}
    for k in range(30):
        a, b = rng.integers(1, 12, 40), rng.integers(1, 12, 40)
        t = np.full(40, 10**9 * k) + rng.integers(0, 5, 40)
        lazy.note_ranges(t, a, b)
        for tt, aa, bb in zip(t.tolist(), a.tolist(), b.tolist(), strict=True):
            eager[(min(aa, bb), max(aa, bb))] = tt
        if k == 10:
            lazy.note_range(7, 3, 2)
            eager[(2, 3)] = 7
    assert lazy.edges == eager
