"""The session file's channels: topics, schema names, JSON schemas, and payload codecs.

Every channel uses message encoding "json" with a "jsonschema" schema. Every message's MCAP
`log_time` and `publish_time` are its `t_ns`, and its MCAP `sequence` is the recorder's `seq`
(0, 1, 2, ... across all channels), so the recorded order is recoverable.

Payloads (JSON floats written by json/repr, which round-trips float64 exactly; NaN/inf as
JSON NaN/Infinity; bytes as base64):

  /mavlink/raw  {"t_ns": int, "link": str, "data_b64": str}        raw MAVLink bytes as received
  /ranges       {"t_ns", "link", "count", "reports_b64"}   the RangeReports of one datagram:
                `count` packed records (source_id, target_id uint32: robot and gateway node
                ids; range_m, std_m float64; little-endian), bit-exact (files before
                node ids held int32: the same bytes for every id they could hold); older files: one {"t_ns", "source_id",
                "target_id", "range_m", "std_m", "link"} per message (both decode)
  /vehicles     {"t_ns", "robot_id", "is_uav": bool, "link"}                      VehicleSeen
  /truth        {"t_ns", "robot_id", "x_m", "y_m"}                                TruthSample
  /ticks        {"t_ns", "iterations"}                       the engine ran `iterations` here
  /control      {"t_ns", "action": "reconfigure"|"reset"|..., "config": {...}}
  /estimates    {"t_ns", "tick", "method", "robot_ids": [int], "position_m": [[x, y]],
                 "iterations", "residual_m", "n_edges", "newest_report_ns", "uav_ids": [int]};
                from ESTIMATE_ARRAYS_FROM robots "count", "robot_ids_b64" (uint32) and
                "position_b64" ((x, y) float64 pairs, little-endian) replace the two lists
  /stats        {"t_ns", "stats": {...}}                     vehicle and link statistics
  /scene        foxglove.SceneUpdate of each estimate (a picture in Foxglove; see foxglove.py)
"""

from __future__ import annotations

import binascii
import json
import math
import struct
from itertools import chain
from operator import attrgetter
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
TRANSFORMS = "/tf"

# one range report inside a /ranges batch: source_id, target_id (uint32, as node ids), range_m,
# std_m (float64)
RANGE_RECORD = struct.Struct("<IIdd")
RANGE_RECORD_LAYOUT = "(source_id uint32, target_id uint32, range_m float64, std_m float64)"

ESTIMATE_ARRAYS_FROM = 1000  # robots: /estimates holds base64 arrays instead of JSON lists

_INT = {"type": "integer"}
_NUM = {"type": "number"}
_STR = {"type": "string"}


def _object(
    name: str, props: dict[str, Any], description: str, optional: tuple[str, ...] = ()
) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "description": description,
        "type": "object",
        "properties": props,
        "required": [k for k in props if k not in optional],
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
                "link": _STR,
                "count": _INT,
                "reports_b64": {"type": "string", "contentEncoding": "base64"},
            },
            "The decoded ranges of one datagram (received on link at t_ns), metres: "
            "reports_b64 holds `count` little-endian records "
            f"{RANGE_RECORD_LAYOUT}. "
            "Files written before batching hold one report per message: "
            "{t_ns, source_id, target_id, range_m, std_m, link}.",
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
                "count": _INT,
                "robot_ids_b64": {"type": "string", "contentEncoding": "base64"},
                "position_b64": {"type": "string", "contentEncoding": "base64"},
                "iterations": _INT,
                "residual_m": _NUM,
                "n_edges": _INT,
                "newest_report_ns": _INT,
                "uav_ids": {"type": "array", "items": _INT},
            },
            "The engine's estimate after a tick; position_m rows follow robot_ids. From "
            f"{ESTIMATE_ARRAYS_FROM} robots, arrays instead: robot_ids_b64 holds `count` "
            "little-endian uint32 ids, position_b64 `count` (x, y) little-endian float64 pairs.",
            optional=("robot_ids", "position_m", "count", "robot_ids_b64", "position_b64"),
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


# -- encoders (hot path: raw frames and range batches are formatted by hand) -----------------
_LINK_JSON: dict[str, bytes] = {}


def link_json(link: str) -> bytes:
    """The JSON string literal of `link` (cached: links are few)."""
    s = _LINK_JSON.get(link)
    if s is None:
        s = json.dumps(str(link)).encode()
        if len(_LINK_JSON) < 1024:
            _LINK_JSON[link] = s
    return s


def encode_raw(t_ns: int, link: str, data: bytes) -> bytes:
    return b'{"t_ns":%d,"link":%b,"data_b64":"%b"}' % (
        t_ns,
        link_json(link),
        binascii.b2a_base64(data, newline=False),
    )


_RAW_HEAD, _RAW_LINK, _RAW_DATA, _RAW_TAIL = b'{"t_ns":', b',"link":"', b'","data_b64":"', b'"}'
_LINKS_READ: dict[bytes, str] = {}


def decode_raw_written(payload: bytes) -> tuple[int, str, bytes] | None:
    """(t_ns, link, data) of a /mavlink/raw payload in the exact form `encode_raw` writes
    (what json.loads and base64 would give, without them); None for any other form (a
    link with escapes, other spacing or key order): decode that as JSON."""
    if not (payload.startswith(_RAW_HEAD) and payload.endswith(_RAW_TAIL)):
        return None
    i = payload.find(_RAW_LINK, 8)
    j = payload.find(_RAW_DATA, i + 9)
    if i < 0 or j < 0:
        return None
    t = payload[8:i]
    if not t.isdigit() or (t[0] == 0x30 and len(t) > 1):  # JSON has no leading zeros
        return None
    name = payload[i + 9 : j]
    link = _LINKS_READ.get(name)
    if link is None:
        if b"\\" in name or b'"' in name or any(c < 0x20 for c in name):
            return None
        try:
            link = name.decode("utf-8")
        except UnicodeDecodeError:
            return None
        if len(_LINKS_READ) < 1024:
            _LINKS_READ[name] = link
    try:
        data = binascii.a2b_base64(payload[j + 14 : -2], strict_mode=True)
    except binascii.Error:
        return None
    return int(t), link, data


_RANGE_FIELDS = attrgetter("source_id", "target_id", "range_m", "std_m")
_BATCH_STRUCTS: dict[int, struct.Struct] = {}


def encode_range_batch(t_ns: int, link: str, reports: list[RangeReport]) -> bytes:
    """One /ranges message: `reports` (all received at t_ns on link), packed records."""
    n = len(reports)
    st = _BATCH_STRUCTS.get(n)
    if st is None:
        st = struct.Struct("<" + "IIdd" * n)
        if n <= 4096:
            _BATCH_STRUCTS[n] = st
    try:
        packed = st.pack(*chain.from_iterable(map(_RANGE_FIELDS, reports)))
    except struct.error:  # numpy scalars and the like: coerce one by one
        packed = b"".join(
            RANGE_RECORD.pack(int(r.source_id), int(r.target_id), float(r.range_m), float(r.std_m))
            for r in reports
        )
    return b'{"t_ns":%d,"link":%b,"count":%d,"reports_b64":"%b"}' % (
        t_ns,
        link_json(link),
        n,
        binascii.b2a_base64(packed, newline=False),
    )


_RECORD_DTYPE = np.dtype([("a", "<u4"), ("b", "<u4"), ("r", "<f8"), ("s", "<f8")])
_U32 = (0, 2**32 - 1)


def encode_range_columns(
    t_ns: int,
    link: str,
    source_id: np.ndarray,
    target_id: np.ndarray,
    range_m: np.ndarray,
    std_m: np.ndarray,
) -> bytes:
    """`encode_range_batch` of the reports these (k,) columns hold, bit for bit; raises
    struct.error, as it does, on an id outside uint32."""
    n = int(source_id.size)
    for ids in (source_id, target_id):
        if n and (int(ids.min()) < _U32[0] or int(ids.max()) > _U32[1]):
            raise struct.error("a robot id does not fit a /ranges record (uint32)")
    rec = np.empty(n, dtype=_RECORD_DTYPE)
    rec["a"], rec["b"], rec["r"], rec["s"] = source_id, target_id, range_m, std_m
    return b'{"t_ns":%d,"link":%b,"count":%d,"reports_b64":"%b"}' % (
        t_ns,
        link_json(link),
        n,
        binascii.b2a_base64(rec.tobytes(), newline=False),
    )


def encode_range(r: RangeReport) -> bytes:
    """A batch of one report."""
    return encode_range_batch(r.t_ns, r.link, [r])


def encode_vehicle(v: VehicleSeen) -> bytes:
    return b'{"t_ns":%d,"robot_id":%d,"is_uav":%b,"link":%b}' % (
        v.t_ns,
        v.robot_id,
        b"true" if v.is_uav else b"false",
        link_json(v.link),
    )


def _json_float(x: float) -> bytes:
    """repr (exact round trip); NaN/Infinity as Python's json spells them."""
    x = float(x)
    return repr(x).encode() if math.isfinite(x) else json.dumps(x).encode()


def encode_truth(s: TruthSample) -> bytes:
    return b'{"t_ns":%d,"robot_id":%d,"x_m":%b,"y_m":%b}' % (
        s.t_ns,
        s.robot_id,
        _json_float(s.x_m),
        _json_float(s.y_m),
    )


def encode_tick(t_ns: int, iterations: int) -> bytes:
    return json.dumps({"t_ns": int(t_ns), "iterations": int(iterations)}).encode()


def encode_control(t_ns: int, action: str, config: dict[str, Any]) -> bytes:
    return json.dumps(
        {"t_ns": int(t_ns), "action": str(action), "config": config}, default=jsonable
    ).encode()


def estimate_payload(est: Estimate) -> dict[str, Any]:
    """The /estimates message as a dict (arrays as base64 from ESTIMATE_ARRAYS_FROM robots:
    a 10,000-robot estimate in JSON lists cost about 20 ms to encode, its arrays 1 ms)."""
    pos = np.asarray(est.position_m, dtype=float).reshape(-1, 2)
    n = len(est.robot_ids)
    head: dict[str, Any] = {"t_ns": int(est.t_ns), "tick": int(est.tick), "method": str(est.method)}
    if n >= ESTIMATE_ARRAYS_FROM:
        ids = np.asarray(est.robot_ids, dtype="<u4")  # the engine's ids are in 0..MAX_ID
        head["count"] = n
        head["robot_ids_b64"] = _b64(ids.tobytes())
        head["position_b64"] = _b64(pos.astype("<f8").tobytes())
    else:
        head["robot_ids"] = [int(r) for r in est.robot_ids]
        head["position_m"] = pos.tolist()
    return {
        **head,
        "iterations": int(est.iterations),
        "residual_m": float(est.residual_m),
        "n_edges": int(est.n_edges),
        "newest_report_ns": int(est.newest_report_ns),
        "uav_ids": [int(r) for r in est.uav_ids],
    }


def _b64(data: bytes) -> str:
    return binascii.b2a_base64(data, newline=False).decode()


def estimate_arrays(p: dict[str, Any]) -> tuple[tuple[int, ...], np.ndarray]:
    """An /estimates payload's robot ids and (n, 2) positions, m (either form); KeyError,
    ValueError or binascii.Error on a malformed one."""
    if "robot_ids_b64" not in p:
        ids = tuple(int(r) for r in p["robot_ids"])
        return ids, np.asarray(p["position_m"], dtype=np.float64).reshape(-1, 2)
    n = int(p["count"])
    raw_ids = binascii.a2b_base64(p["robot_ids_b64"])
    raw_pos = binascii.a2b_base64(p["position_b64"])
    if len(raw_ids) != 4 * n or len(raw_pos) != 16 * n:
        raise ValueError(f"count {n} does not match the arrays' lengths")
    ids = tuple(np.frombuffer(raw_ids, dtype="<u4").astype(np.int64).tolist())
    pos = np.frombuffer(raw_pos, dtype="<f8").astype(np.float64).reshape(n, 2)
    return ids, pos


def estimate_robot_ids(p: dict[str, Any]) -> tuple[int, ...]:
    """An /estimates payload's robot ids (either form; () when it has none)."""
    if "robot_ids_b64" not in p:
        return tuple(int(r) for r in p.get("robot_ids", ()))
    return estimate_arrays(p)[0]


def encode_estimate(est: Estimate) -> bytes:
    return json.dumps(estimate_payload(est)).encode()


def encode_stats(t_ns: int, stats: dict[str, Any]) -> bytes:
    return json.dumps({"t_ns": int(t_ns), "stats": stats}, default=jsonable).encode()


def jsonable(obj: Any) -> Any:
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
def decode_ranges(p: dict[str, Any]) -> list[RangeReport]:
    """The reports of one /ranges message: a batch, or (older files) a single report.
    Raises KeyError/TypeError/ValueError/binascii.Error on a malformed payload."""
    if "reports_b64" not in p:
        return [
            RangeReport(
                t_ns=int(p["t_ns"]),
                source_id=int(p["source_id"]),
                target_id=int(p["target_id"]),
                range_m=float(p["range_m"]),
                std_m=float(p["std_m"]),
                link=str(p.get("link", "")),
            )
        ]
    t_ns, link, n = int(p["t_ns"]), str(p["link"]), int(p["count"])
    packed = binascii.a2b_base64(p["reports_b64"], strict_mode=True)
    if len(packed) != n * RANGE_RECORD.size:
        raise ValueError(f"{len(packed)} bytes of reports, expected {n} x {RANGE_RECORD.size}")
    return [
        RangeReport(t_ns, a, b, r, sd, link) for a, b, r, sd in RANGE_RECORD.iter_unpack(packed)
    ]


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
    return binascii.a2b_base64(p["data_b64"], strict_mode=True)
