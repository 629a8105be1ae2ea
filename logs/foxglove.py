"""Estimates as `foxglove.SceneUpdate`, so a session file opens in Foxglove as a picture.

Foxglove recognises a JSON channel by its schema name; times are {sec, nsec}. One entity
("swarm", frame "swarm") per estimate: a sphere per robot (UAVs red, UGVs blue) and a label.
The JSON schema below covers the fields written here (a subset of the published schema).
"""

from __future__ import annotations

import json
from typing import Any

from dcl_gcs.events import Estimate

SCENE_SCHEMA_NAME = "foxglove.SceneUpdate"
FRAME_ID = "swarm"
SPHERE_M = 0.04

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

SCENE_SCHEMA: dict[str, Any] = {
    "title": SCENE_SCHEMA_NAME,
    "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": _ANY_ARRAY,
        "entities": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "timestamp": _TIME,
                    "frame_id": {"type": "string"},
                    "id": {"type": "string"},
                    "lifetime": _TIME,
                    "frame_locked": {"type": "boolean"},
                    "metadata": _ANY_ARRAY,
                    "arrows": _ANY_ARRAY,
                    "cubes": _ANY_ARRAY,
                    "spheres": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR},
                        },
                    },
                    "cylinders": _ANY_ARRAY,
                    "lines": _ANY_ARRAY,
                    "triangles": _ANY_ARRAY,
                    "texts": _ANY_ARRAY,
                    "models": _ANY_ARRAY,
                },
            },
        },
    },
}

_UGV = {"r": 0.12, "g": 0.47, "b": 0.71, "a": 1.0}
_UAV = {"r": 0.84, "g": 0.15, "b": 0.16, "a": 1.0}
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _pose(x: float, y: float, z: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": z}, "orientation": _IDENTITY}


def scene_update(est: Estimate) -> dict[str, Any]:
    """The SceneUpdate message (a dict) for one estimate."""
    stamp = {"sec": int(est.t_ns // 1_000_000_000), "nsec": int(est.t_ns % 1_000_000_000)}
    uav = set(est.uav_ids)
    size = {"x": SPHERE_M, "y": SPHERE_M, "z": SPHERE_M}
    spheres = []
    texts = []
    for rid, (x, y) in zip(est.robot_ids, est.position_m, strict=True):
        spheres.append({"pose": _pose(x, y), "size": size, "color": _UAV if rid in uav else _UGV})
        texts.append(
            {
                "pose": _pose(x, y, SPHERE_M),
                "billboard": True,
                "font_size": 12.0,
                "scale_invariant": True,
                "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
                "text": str(rid),
            }
        )
    entity = {
        "timestamp": stamp,
        "frame_id": FRAME_ID,
        "id": "swarm",
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [
            {"key": "method", "value": est.method},
            {"key": "tick", "value": str(est.tick)},
        ],
        "arrows": [],
        "cubes": [],
        "spheres": spheres,
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": texts,
        "models": [],
    }
    return {"deletions": [], "entities": [entity]}


def encode_scene(est: Estimate) -> bytes:
    return json.dumps(scene_update(est)).encode()
