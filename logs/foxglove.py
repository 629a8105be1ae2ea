"""Estimates as a Foxglove 3D scene: `foxglove.SceneUpdate` on /scene and the swarm frame as
`foxglove.FrameTransform` on /tf, so a session file opens in Foxglove as a picture.

Foxglove recognises a JSON channel by its schema name; times are {sec, nsec}. Each scene
has these entities, all in frame "swarm" (FRAME_ID), placed in "world" by the transform:

- "robots": a sphere per UGV (blue), a cube per UAV (red), each labelled ("7", "UAV 1");
- "graph": the sensing graph, one line per robot pair ranged within EDGE_TTL_NS;
- "truth": when truth is known for 3 robots or more, each robot's truth as a small grey
  sphere, moved onto the estimate by the best rigid motion (the estimate's frame is the
  solver's own), so the gap between a robot and its ghost is its error;
- "uncertainty": when per-robot `std_m` is given ((n,) or (n, 2) m, 1 sigma), a flat
  translucent ellipse of 2 sigma per robot.

The JSON schemas below cover the fields written here (subsets of the published ones);
tests validate every message against `@foxglove/schemas`' full schemas.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from dcl_gcs.events import Estimate
from dcl_gcs.frame import SwarmFrame
from logs import schemas as s

SCENE_SCHEMA_NAME = "foxglove.SceneUpdate"
TRANSFORM_SCHEMA_NAME = "foxglove.FrameTransform"
FRAME_ID = "swarm"
WORLD_FRAME_ID = "world"
SPHERE_M = 0.04
TRUTH_SPHERE_M = 0.025
EDGE_TTL_NS = 2_000_000_000  # a pair ranged within this before the estimate is drawn
PENDING_RANGES = 1_000_000  # ranges noted as arrays before they are landed in the pair map

_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
_VEC3 = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in ("x", "y", "z")},
}
_QUAT = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in ("x", "y", "z", "w")},
}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in ("r", "g", "b", "a")}}
_ANY_ARRAY = {"type": "array", "items": {"type": "object"}}


def _items(props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": {"type": "object", "properties": props}}


SCENE_SCHEMA: dict[str, Any] = {
    "title": SCENE_SCHEMA_NAME,
    "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": _ANY_ARRAY,
        "entities": _items(
            {
                "timestamp": _TIME,
                "frame_id": {"type": "string"},
                "id": {"type": "string"},
                "lifetime": _TIME,
                "frame_locked": {"type": "boolean"},
                "metadata": _ANY_ARRAY,
                "arrows": _ANY_ARRAY,
                "cubes": _items({"pose": _POSE, "size": _VEC3, "color": _COLOR}),
                "spheres": _items({"pose": _POSE, "size": _VEC3, "color": _COLOR}),
                "cylinders": _items(
                    {
                        "pose": _POSE,
                        "size": _VEC3,
                        "bottom_scale": {"type": "number"},
                        "top_scale": {"type": "number"},
                        "color": _COLOR,
                    }
                ),
                "lines": _items(
                    {
                        "type": {"type": "integer"},
                        "pose": _POSE,
                        "thickness": {"type": "number"},
                        "scale_invariant": {"type": "boolean"},
                        "points": {"type": "array", "items": _VEC3},
                        "color": _COLOR,
                        "colors": _ANY_ARRAY,
                        "indices": {"type": "array", "items": {"type": "integer"}},
                    }
                ),
                "triangles": _ANY_ARRAY,
                "texts": _ANY_ARRAY,
                "models": _ANY_ARRAY,
            }
        ),
    },
}

TRANSFORM_SCHEMA: dict[str, Any] = {
    "title": TRANSFORM_SCHEMA_NAME,
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": _QUAT,
    },
}

CHANNELS: dict[str, tuple[str, dict[str, Any]]] = {
    s.SCENE: (SCENE_SCHEMA_NAME, SCENE_SCHEMA),
    s.TRANSFORMS: (TRANSFORM_SCHEMA_NAME, TRANSFORM_SCHEMA),
}

_UGV = {"r": 0.12, "g": 0.47, "b": 0.71, "a": 1.0}
_UAV = {"r": 0.84, "g": 0.15, "b": 0.16, "a": 1.0}
_EDGE = {"r": 0.6, "g": 0.6, "b": 0.6, "a": 0.6}
_TRUTH = {"r": 0.5, "g": 0.5, "b": 0.5, "a": 0.7}
_SIGMA = {"r": 1.0, "g": 0.65, "b": 0.0, "a": 0.25}
_WHITE = {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0}
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_FOREVER = {"sec": 0, "nsec": 0}
_COMPACT = (",", ":")


def _stamp(t_ns: int) -> dict[str, int]:
    return {"sec": int(t_ns // 1_000_000_000), "nsec": int(t_ns % 1_000_000_000)}


def _point(x: float, y: float, z: float = 0.0) -> dict[str, float]:
    """A Vector3 rounded to 0.1 mm (a picture: /estimates holds the exact values)."""
    return {"x": round(float(x), 4), "y": round(float(y), 4), "z": round(float(z), 4)}


def _pose(x: float, y: float, z: float = 0.0) -> dict[str, Any]:
    return {"position": _point(x, y, z), "orientation": _IDENTITY}


def _entity(t_ns: int, eid: str, **prims: list[dict[str, Any]]) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "timestamp": _stamp(t_ns),
        "frame_id": FRAME_ID,
        "id": eid,
        "lifetime": _FOREVER,
        "frame_locked": False,
        "metadata": [],
    }
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts"):
        entity[kind] = prims.get(kind, [])
    entity["models"] = []
    return entity


def _robots(est: Estimate) -> dict[str, Any]:
    uav = set(est.uav_ids)
    size = _point(SPHERE_M, SPHERE_M, SPHERE_M)
    spheres: list[dict[str, Any]] = []
    cubes: list[dict[str, Any]] = []
    texts: list[dict[str, Any]] = []
    for rid, (x, y) in zip(est.robot_ids, est.position_m, strict=True):
        shape = {"pose": _pose(x, y), "size": size, "color": _UAV if rid in uav else _UGV}
        (cubes if rid in uav else spheres).append(shape)
        texts.append(
            {
                "pose": _pose(x, y, SPHERE_M),
                "billboard": True,
                "font_size": 12.0,
                "scale_invariant": True,
                "color": _WHITE,
                "text": f"UAV {rid}" if rid in uav else str(rid),
            }
        )
    entity = _entity(est.t_ns, "robots", spheres=spheres, cubes=cubes, texts=texts)
    entity["metadata"] = [
        {"key": "method", "value": est.method},
        {"key": "tick", "value": str(est.tick)},
        {"key": "residual_m", "value": repr(float(est.residual_m))},
    ]
    return entity


def _graph(est: Estimate, edges: Mapping[tuple[int, int], int]) -> dict[str, Any]:
    """One LINE_LIST over the robots' positions, pairs given as indices (no repeated points)."""
    index = {rid: k for k, rid in enumerate(est.robot_ids)}
    oldest = est.t_ns - EDGE_TTL_NS
    indices: list[int] = []
    for (a, b), t in sorted(edges.items()):
        ia, ib = index.get(a), index.get(b)
        if ia is not None and ib is not None and t >= oldest:  # known robots, ranged lately
            indices += (ia, ib)
    line = {
        "type": 2,  # LINE_LIST: segments points[indices[0]]-points[indices[1]], ...
        "pose": _pose(0.0, 0.0),
        "thickness": 1.5,
        "scale_invariant": True,
        "points": [_point(x, y) for x, y in est.position_m],
        "color": _EDGE,
        "colors": [],
        "indices": indices,
    }
    return _entity(est.t_ns, "graph", lines=[line] if indices else [])


def _truth(est: Estimate, truth: Mapping[int, tuple[float, float]]) -> dict[str, Any] | None:
    common = [k for k, rid in enumerate(est.robot_ids) if rid in truth]
    if len(common) < 3:
        return None
    from dcl_gcs.metrics import align_rigid  # lazy: it pulls in scipy (dcl_gcs.graph)

    t = np.array([truth[est.robot_ids[k]] for k in common], dtype=np.float64)
    placed = align_rigid(est.position_m[common], t)  # truth moved onto the estimate
    size = _point(TRUTH_SPHERE_M, TRUTH_SPHERE_M, TRUTH_SPHERE_M)
    spheres = [{"pose": _pose(x, y), "size": size, "color": _TRUTH} for x, y in placed]
    return _entity(est.t_ns, "truth", spheres=spheres)


def _uncertainty(est: Estimate, std_m: np.ndarray) -> dict[str, Any]:
    n = len(est.robot_ids)
    sd = np.asarray(std_m, dtype=np.float64)
    sd = np.repeat(sd.reshape(n, 1), 2, axis=1) if sd.shape == (n,) else sd.reshape(n, 2)
    cylinders = [
        {
            "pose": _pose(x, y),
            "size": _point(4 * sx, 4 * sy, 0.002),  # diameter 2 x 2 sigma
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": _SIGMA,
        }
        for (x, y), (sx, sy) in zip(est.position_m, sd, strict=True)
        if np.isfinite(sx) and np.isfinite(sy)
    ]
    return _entity(est.t_ns, "uncertainty", cylinders=cylinders)


def scene_update(
    est: Estimate,
    edges: Mapping[tuple[int, int], int] | None = None,
    truth: Mapping[int, tuple[float, float]] | None = None,
    std_m: np.ndarray | None = None,
) -> dict[str, Any]:
    """The SceneUpdate message (a dict) for one estimate. edges: (id, id) -> newest range
    time (ns), each pair once; truth: id -> (x_m, y_m) in the truth frame; std_m: (n,) or (n, 2), 1 sigma."""
    entities = [_robots(est), _graph(est, edges or {})]
    t = _truth(est, truth) if truth else None
    if t is not None:
        entities.append(t)
    if std_m is not None:
        entities.append(_uncertainty(est, std_m))
    return {"deletions": [], "entities": entities}


def _quaternion(m: np.ndarray) -> dict[str, float]:
    """{x, y, z, w} of a proper 3x3 rotation matrix."""
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = math.copysign(
        math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0, m[2, 1] - m[1, 2]
    )
    y = math.copysign(
        math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0, m[0, 2] - m[2, 0]
    )
    z = math.copysign(
        math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0, m[1, 0] - m[0, 1]
    )
    return {"x": x, "y": y, "z": z, "w": w}


def frame_transform(
    t_ns: int, rotation: np.ndarray | None = None, translation_m: np.ndarray | None = None
) -> dict[str, Any]:
    """The FrameTransform placing the swarm frame (the estimate's own) in the world frame:
    identity, or the anchored NED frame of `dcl_gcs.frame` (ne = R p + t, R (2, 2); a
    mirror R is made a proper rotation by flipping z, which the planar scene does not use)."""
    if rotation is None or translation_m is None:
        quat, shift = _IDENTITY, _point(0.0, 0.0)
    else:
        m = np.eye(3)
        m[:2, :2] = rotation
        m[2, 2] = float(np.sign(np.linalg.det(rotation))) or 1.0
        quat = _quaternion(m)
        shift = _point(float(translation_m[0]), float(translation_m[1]))
    return {
        "timestamp": _stamp(t_ns),
        "parent_frame_id": WORLD_FRAME_ID,
        "child_frame_id": FRAME_ID,
        "translation": shift,
        "rotation": quat,
    }


def encode_scene(
    est: Estimate,
    edges: Mapping[tuple[int, int], int] | None = None,
    truth: Mapping[int, tuple[float, float]] | None = None,
    std_m: np.ndarray | None = None,
) -> bytes:
    return json.dumps(scene_update(est, edges, truth, std_m), separators=_COMPACT).encode()


def encode_transform(
    t_ns: int, rotation: np.ndarray | None = None, translation_m: np.ndarray | None = None
) -> bytes:
    return json.dumps(frame_transform(t_ns, rotation, translation_m), separators=_COMPACT).encode()


class SceneState:
    """What a scene draws besides the estimate: the robot pairs ranged lately and each
    robot's newest truth, fed in session order (the recorder and the live server each
    keep one). frame: when given, /tf places the swarm in its anchored NED frame."""

    def __init__(self, frame: SwarmFrame | None = None) -> None:
        self.frame = frame
        self._edges: dict[tuple[int, int], int] = {}  # (low id, high id) -> newest range, ns
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._pending_n = 0
        self.truth: dict[int, tuple[float, float]] = {}

    @property
    def edges(self) -> dict[tuple[int, int], int]:
        """(low id, high id) -> the newest range's time, ns, over every range noted."""
        self._land()
        return self._edges

    @edges.setter
    def edges(self, edges: dict[tuple[int, int], int]) -> None:
        self._land()
        self._edges = edges

    def note_range(self, t_ns: int, a: int, b: int) -> None:
        self._land()
        self._edges[(a, b) if a < b else (b, a)] = t_ns

    def note_ranges(self, t_ns: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        """`note_range` of each (k,) entry in order (kept as arrays until a scene is drawn:
        a picture every few seconds of 10,000 robots must not cost a dict entry a range)."""
        self._pending.append((np.asarray(t_ns), np.asarray(a), np.asarray(b)))
        self._pending_n += len(self._pending[-1][0])
        if self._pending_n > PENDING_RANGES:
            self._land()

    def _land(self) -> None:
        """The pending ranges into `_edges`: the last noted of each pair wins, as in order."""
        if not self._pending:
            return
        t, a, b = (np.concatenate(c) for c in zip(*self._pending, strict=True))
        self._pending, self._pending_n = [], 0
        lo, hi = np.minimum(a, b).astype(np.uint64), np.maximum(a, b).astype(np.uint64)
        key = (lo << np.uint64(32)) | hi  # node ids are uint32
        # the last occurrence of each pair: the first of the reversed arrays
        _, first = np.unique(key[::-1], return_index=True)
        keep = len(t) - 1 - first
        self._edges.update(
            zip(
                zip(lo[keep].tolist(), hi[keep].tolist(), strict=True),
                t[keep].tolist(),
                strict=True,
            )
        )

    def note_truth(self, robot_id: int, x_m: float, y_m: float) -> None:
        self.truth[robot_id] = (x_m, y_m)

    def messages(self, est: Estimate, std_m: np.ndarray | None = None) -> list[tuple[str, bytes]]:
        """(topic, JSON) of the /scene and /tf messages for `est` (stale pairs pruned)."""
        if len(self.edges) > 4 * len(est.robot_ids) ** 2 + 64:
            oldest = est.t_ns - EDGE_TTL_NS
            self.edges = {k: t for k, t in self.edges.items() if t >= oldest}
        framed = self.frame.update(est) if self.frame is not None else None
        if framed is None:
            tf = encode_transform(est.t_ns)
        else:
            tf = encode_transform(est.t_ns, framed.rotation, framed.translation_m)
        return [(s.SCENE, encode_scene(est, self.edges, self.truth, std_m)), (s.TRANSFORMS, tf)]
