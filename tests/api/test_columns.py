"""The stream's lean form (`api.columns`): the same tick as the default message, as columns,
with the edges only when they change and once a second."""

from __future__ import annotations

import json

import numpy as np

from api.columns import ColumnStream
from api.models import TickColumns
from api.shaping import tick_message
from dcl_gcs.engine import EdgeTable
from dcl_gcs.events import Estimate
from dcl_gcs.scoring import Scored


def table(*pairs: tuple[int, int]) -> EdgeTable:
    """The engine's edges between these robot id pairs, as the stream is handed them."""
    ab = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    m = len(ab)
    return EdgeTable(0, ab[:, 0], ab[:, 1], np.ones(m), np.full(m, 0.01), np.zeros(m, np.int64))


def estimate(t_s: float, tick: int, rng: np.random.Generator) -> Estimate:
    return Estimate(
        int(t_s * 1e9),
        tick,
        "dcl-sparse",
        (3, 1, 2),
        rng.normal(size=(3, 2)),
        20,
        0.01,
        2,
        uav_ids=(2,),
        status=("localized", "ambiguous", "bogus"),
        std_m=np.array([0.012345678, np.inf, 0.5]),
    )


def test_the_columns_say_what_the_default_message_says() -> None:
    rng = np.random.default_rng(0)
    est = estimate(1.0, 7, rng)
    score = Scored(
        est.t_ns,
        7,
        1.5,
        0.02,
        robot_ids=np.array([3, 1]),
        aligned=np.array([[0.1, 0.2], [0.3, 0.4]]),
        truth=np.array([[0.0, 0.0], [1.0, 1.0]]),
    )
    edges = table((3, 1), (1, 2), (2, 9))  # 9 is no robot of the tick: left out
    up = {1: False}
    wire = json.loads(ColumnStream().message(est, score, up, edges))
    TickColumns.model_validate(wire)  # the documented schema
    full = json.loads(tick_message(est, score, up, edges.views).to_json())
    robots = [
        {"id": i, "x_m": x, "y_m": y, "kind": "UAV" if i in wire["uav"] else "UGV", "up": u,
         "status": s, "std_m": d}
        for i, x, y, u, s, d in zip(
            wire["ids"], wire["x_m"], wire["y_m"], wire["up"], wire["status"], wire["std_m"],
            strict=True,
        )
    ]  # fmt: skip
    for r, f in zip(robots, full["robots"], strict=True):
        assert abs(r.pop("x_m") - f.pop("x_m")) <= 5e-7 and abs(r.pop("y_m") - f.pop("y_m")) <= 5e-7
        assert r.pop("std_m") == (None if f["std_m"] is None else round(f["std_m"], 6))
        f.pop("std_m")
        assert r == f
    assert wire["edges"] == [a for e in full["edges"] for a in e] == [3, 1, 1, 2]
    aligned = wire["aligned"]
    assert [{"id": i, "x_m": x, "y_m": y} for i, x, y in zip(aligned["ids"], aligned["x_m"], aligned["y_m"], strict=True)] == full["aligned"]  # fmt: skip
    for key in ("t_ns", "tick", "method", "ale", "rmse_m", "iterations", "residual_m", "type"):
        assert wire[key] == full[key], key


def test_edges_when_they_change_and_once_a_second() -> None:
    rng = np.random.default_rng(1)
    stream = ColumnStream(edges_every_s=1.0)
    graph = [(3, 1), (1, 2)]
    sent = []
    for k in range(25):  # 10 Hz for 2.5 s; the graph changes at tick 13
        edges = table(*graph) if k < 13 else table(*graph[:1])
        sent.append(json.loads(stream.message(estimate(k / 10, k, rng), None, {}, edges))["edges"])
    with_edges = [k for k, e in enumerate(sent) if e is not None]
    assert with_edges == [0, 10, 13, 23]
    assert sent[10] == [3, 1, 1, 2] and sent[13] == sent[23] == [3, 1]
    # a seek back in a replay (tick time goes backwards) sends them again
    again = stream.message(estimate(0.5, 5, rng), None, {}, table(*graph[:1]))
    assert json.loads(again)["edges"] == [3, 1]


def test_an_unassessed_tick_has_no_status_or_std_columns() -> None:
    est = Estimate(5, 1, "s1", (1, 2), np.zeros((2, 2)), 1, 0.0, 1)
    wire = json.loads(ColumnStream().message(est, None, {}, table()))
    TickColumns.model_validate(wire)
    assert wire["status"] is None and wire["std_m"] is None and wire["aligned"] is None
    assert wire["edges"] == [] and wire["up"] == [True, True]
