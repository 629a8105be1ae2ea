"""The session file's channels: topics, schema names, JSON schemas, and payload codecs.

Every channel uses message encoding "json" with a "jsonschema" schema. Every message's MCAP
`log_time` and `publish_time` are its `t_ns`, and its MCAP `sequence` is the recorder's `seq`
(0, 1, 2, ... across all channels), so the recorded order is recoverable.

Payloads (floats written with repr, which round-trips float64 exactly; NaN/inf as JSON
NaN/Infinity):

  /mavlink/raw  {"t_ns": int, "link": str, "data_b64": str}        raw MAVLink bytes as received
  /ranges       {"t_ns", "source_id", "target_id", "range_m", "std_m", "link"}   RangeReport
  /vehicles     {"t_ns", "robot_id", "is_uav": bool, "link"}                      VehicleSeen
  /truth        {"t_ns", "robot_id", "x_m", "y_m"}                                TruthSample
  /ticks        {"t_ns", "iterations"}                       the engine ran `iterations` here
  /control      {"t_ns", "action": "reconfigure"|"reset"|..., "config": {...}}
  /estimates    {"t_ns", "tick", "method", "robot_ids": [int], "position_m": [[x, y]],
                 "iterations", "residual_m", "n_edges", "newest_report_ns", "uav_ids": [int]}
  /stats        {"t_ns", "stats": {...}}                     vehicle and link statistics
  /scene        foxglove.SceneUpdate of each estimate (a picture in Foxglove; see foxglove.py)
"""

from __future__ import annotations

import base64
import json
import math
from typing import Any

import numpy as np

from dcl_gcs.events import Estimate, RangeReport, TruthSample, VehicleSeen

RAW = "/mavlink/raw"
RANGES = "/ranges"
VEHICLES = "/vehicles"
TRUTH = "/truth"
TICKS = "/ticks"
CONTROL = "/control"
ESTIMATES = "/estimates"
STATS = "/stats"
SCENE = "/scene"

_INT = {"type": "integer"}
_NUM = {"type": "number"}
_STR = {"type": "string"}


def _object(name: str, props: dict[str, Any], description: str) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "description": description,
        "type": "object",
        "properties": props,
        "required": list(props),
    }


# topic -> (schema name, JSON schema); the foxglove channel is in foxglove.py
SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    RAW: (
        "dcl_gcs.RawFrame",
        _object(
            "dcl_gcs.RawFrame",
            {
                "t_ns": _INT,
                "link": _STR,
                "data_b64": {"type": "string", "contentEncoding": "base64"},
            },
            "Raw MAVLink bytes as received on a link, with the receive time (ns).",
        ),
    ),
    RANGES: (
        "dcl_gcs.RangeReport",
        _object(
            "dcl_gcs.RangeReport",
            {
                "t_ns": _INT,
                "source_id": _INT,
                "target_id": _INT,
                "range_m": _NUM,
                "std_m": _NUM,
                "link": _STR,
            },
            "A decoded range between two vehicles (MAVLink system ids), metres.",
        ),
    ),
    VEHICLES: (
        "dcl_gcs.VehicleSeen",
        _object(
            "dcl_gcs.VehicleSeen",
            {"t_ns": _INT, "robot_id": _INT, "is_uav": {"type": "boolean"}, "link": _STR},
            "A vehicle announced itself (HEARTBEAT).",
        ),
    ),
    TRUTH: (
        "dcl_gcs.TruthSample",
        _object(
            "dcl_gcs.TruthSample",
            {"t_ns": _INT, "robot_id": _INT, "x_m": _NUM, "y_m": _NUM},
            "Ground truth of one robot, from a source that knows it (the emulator).",
        ),
    ),
    TICKS: (
        "dcl_gcs.Tick",
        _object(
            "dcl_gcs.Tick",
            {"t_ns": _INT, "iterations": _INT},
            "The engine ran `iterations` iterations at t_ns; replay re-runs it.",
        ),
    ),
    CONTROL: (
        "dcl_gcs.Control",
        _object(
            "dcl_gcs.Control",
            {"t_ns": _INT, "action": _STR, "config": {"type": "object"}},
            "An operator action on the engine (reconfigure, reset) and the config after it.",
        ),
    ),
    ESTIMATES: (
        "dcl_gcs.Estimate",
        _object(
            "dcl_gcs.Estimate",
            {
                "t_ns": _INT,
                "tick": _INT,
                "method": _STR,
                "robot_ids": {"type": "array", "items": _INT},
                "position_m": {
                    "type": "array",
                    "items": {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2},
                },
                "iterations": _INT,
                "residual_m": _NUM,
                "n_edges": _INT,
                "newest_report_ns": _INT,
                "uav_ids": {"type": "array", "items": _INT},
            },
            "The engine's estimate after a tick; position_m rows follow robot_ids.",
        ),
    ),
    STATS: (
        "dcl_gcs.Stats",
        _object(
            "dcl_gcs.Stats",
            {"t_ns": _INT, "stats": {"type": "object"}},
            "Vehicle and link statistics (counters, loss, rates).",
        ),
    ),
}


def schema_bytes(schema: dict[str, Any]) -> bytes:
    return json.dumps(schema, sort_keys=True).encode()


# -- encoders (hot path: raw frames and ranges are formatted by hand, about 5x json.dumps) --
_LINK_JSON: dict[str, str] = {}


def _link_json(link: str) -> str:
    s = _LINK_JSON.get(link)
    if s is None:
        s = json.dumps(link)
        if len(_LINK_JSON) < 1024:
            _LINK_JSON[link] = s
    return s


def encode_raw(t_ns: int, link: str, data: bytes) -> bytes:
    b64 = base64.b64encode(data).decode("ascii")
    return f'{{"t_ns":{int(t_ns)},"link":{_link_json(link)},"data_b64":"{b64}"}}'.encode()


def _float(x: float) -> str:
    """repr (exact round trip); NaN/Infinity spelled as Python's json spells them."""
    x = float(x)
    return repr(x) if math.isfinite(x) else json.dumps(x)


def encode_range(r: RangeReport) -> bytes:
    return (
        f'{{"t_ns":{int(r.t_ns)},"source_id":{int(r.source_id)},"target_id":{int(r.target_id)},'
        f'"range_m":{_float(r.range_m)},"std_m":{_float(r.std_m)},"link":{_link_json(r.link)}}}'
    ).encode()


def encode_vehicle(v: VehicleSeen) -> bytes:
    return json.dumps(
        {"t_ns": int(v.t_ns), "robot_id": int(v.robot_id), "is_uav": bool(v.is_uav), "link": v.link}
    ).encode()


def encode_truth(s: TruthSample) -> bytes:
    return json.dumps(
        {"t_ns": int(s.t_ns), "robot_id": int(s.robot_id), "x_m": float(s.x_m), "y_m": float(s.y_m)}
    ).encode()


def encode_tick(t_ns: int, iterations: int) -> bytes:
    return json.dumps({"t_ns": int(t_ns), "iterations": int(iterations)}).encode()


def encode_control(t_ns: int, action: str, config: dict[str, Any]) -> bytes:
    return json.dumps(
        {"t_ns": int(t_ns), "action": str(action), "config": config}, default=_jsonable
    ).encode()


def estimate_payload(est: Estimate) -> dict[str, Any]:
    pos = np.asarray(est.position_m, dtype=float).reshape(-1, 2)
    return {
        "t_ns": int(est.t_ns),
        "tick": int(est.tick),
        "method": str(est.method),
        "robot_ids": [int(r) for r in est.robot_ids],
        "position_m": pos.tolist(),
        "iterations": int(est.iterations),
        "residual_m": float(est.residual_m),
        "n_edges": int(est.n_edges),
        "newest_report_ns": int(est.newest_report_ns),
        "uav_ids": [int(r) for r in est.uav_ids],
    }


def encode_estimate(est: Estimate) -> bytes:
    return json.dumps(estimate_payload(est)).encode()


def encode_stats(t_ns: int, stats: dict[str, Any]) -> bytes:
    return json.dumps({"t_ns": int(t_ns), "stats": stats}, default=_jsonable).encode()


def _jsonable(obj: Any) -> Any:
    """numpy scalars/arrays, tuples of dataclass fields and the like, for config and stats."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if hasattr(obj, "__dataclass_fields__"):
        from dataclasses import asdict

        return asdict(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    return str(obj)


# -- decoders -------------------------------------------------------------------------------
def decode_range(p: dict[str, Any]) -> RangeReport:
    return RangeReport(
        t_ns=int(p["t_ns"]),
        source_id=int(p["source_id"]),
        target_id=int(p["target_id"]),
        range_m=float(p["range_m"]),
        std_m=float(p["std_m"]),
        link=str(p.get("link", "")),
    )


def decode_vehicle(p: dict[str, Any]) -> VehicleSeen:
    return VehicleSeen(
        t_ns=int(p["t_ns"]),
        robot_id=int(p["robot_id"]),
        is_uav=bool(p["is_uav"]),
        link=str(p.get("link", "")),
    )


def decode_truth(p: dict[str, Any]) -> TruthSample:
    return TruthSample(
        t_ns=int(p["t_ns"]), robot_id=int(p["robot_id"]), x_m=float(p["x_m"]), y_m=float(p["y_m"])
    )


def decode_raw_data(p: dict[str, Any]) -> bytes:
    return base64.b64decode(p["data_b64"], validate=True)
