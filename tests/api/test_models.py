"""The pydantic models mirror the views field for field; MethodName is the registry's."""

from __future__ import annotations

import dataclasses
from typing import get_args

import pytest
from pydantic import BaseModel

from api import models, views
from dcl_gcs.methods import METHODS

PAIRS = [
    (views.RecordingStatus, models.RecordingStatus),
    (views.TickTiming, models.TickTiming),
    (views.Health, models.Health),
    (views.Ready, models.Ready),
    (views.LinkShare, models.LinkShare),
    (views.VehicleLink, models.VehicleLink),
    (views.LinkView, models.Link),
    (views.RobotView, models.Robot),
    (views.EdgeView, models.Edge),
    (views.GraphView, models.Graph),
    (views.RobotEstimate, models.RobotEstimate),
    (views.PlacedRobot, models.PlacedRobot),
    (views.EstimateView, models.Estimates),
    (views.TickMessage, models.TickMessage),
    (views.AlePoint, models.AlePoint),
    (views.Traffic, models.Traffic),
    (views.WebSocketFigures, models.WebSocketFigures),
    (views.MetricsView, models.Metrics),
    (views.SolverSettings, models.SolverSettings),
    (views.EngineSettings, models.EngineSettings),
    (views.SessionInfoView, models.SessionInfo),
    (views.ConfigUpdate, models.ConfigChange),
    (views.ReplayStatus, models.ReplayStatus),
    (views.ReplayCommand, models.ReplayCommand),
]


@pytest.mark.parametrize(("view", "model"), PAIRS, ids=[v.__name__ for v, _ in PAIRS])
def test_model_mirrors_view(view: type, model: type[BaseModel]) -> None:
    assert [f.name for f in dataclasses.fields(view)] == list(model.model_fields)


def test_every_view_has_its_model() -> None:
    mirrored = {v for v, _ in PAIRS}
    frozen = {
        obj
        for obj in vars(views).values()
        if isinstance(obj, type)
        and dataclasses.is_dataclass(obj)
        and obj.__module__ == views.__name__
    }
    assert frozen == mirrored


def test_method_names_come_from_the_registry() -> None:
    assert get_args(models.MethodName) == tuple(METHODS)
