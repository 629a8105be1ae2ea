"""A live Foxglove WebSocket server (foxglove-sdk): the recording's /scene and /tf channels
streamed while the service runs, so the Foxglove app connects to the live swarm
(`ws://HOST:PORT`, opt-in; 8765 is Foxglove's usual port). With a `SwarmFrame`, /tf
places the swarm in its anchored NED frame ("world").

Feed it what the recorder gets: `event` for ranges and truth (they shape the scene) and
`estimate` after each tick. A scene is encoded only while some client subscribes to it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dcl_gcs.events import Estimate, RangeReport, TruthSample, VehicleSeen
from dcl_gcs.frame import SwarmFrame
from logs import foxglove
from logs import schemas as s

DEFAULT_PORT = 8765


class FoxgloveLive:
    """The server on `host:port` (port 0: any free one, see `port`); `close()` stops it."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, frame: SwarmFrame | None = None
    ) -> None:
        import foxglove as sdk

        self._context = sdk.Context()  # own channels, apart from any other foxglove use
        self._channels: dict[str, Any] = {
            topic: sdk.Channel(
                topic,
                schema=sdk.Schema(name=name, encoding="jsonschema", data=s.schema_bytes(schema)),
                message_encoding="json",
                context=self._context,
            )
            for topic, (name, schema) in foxglove.CHANNELS.items()
        }
        self._server = sdk.start_server(name="dcl-gcs", host=host, port=port, context=self._context)
        self._scene = foxglove.SceneState(frame)  # frame: /tf in the anchored NED frame

    @property
    def port(self) -> int:
        return int(self._server.port)

    def event(self, ev: RangeReport | VehicleSeen | TruthSample) -> None:
        """A domain event, as given to the recorder (ranges and truth shape the scene)."""
        if isinstance(ev, RangeReport):
            self._scene.note_range(ev.t_ns, ev.source_id, ev.target_id)
        elif isinstance(ev, TruthSample):
            self._scene.note_truth(ev.robot_id, ev.x_m, ev.y_m)

    def estimate(self, est: Estimate, std_m: np.ndarray | None = None) -> None:
        """Send the scene and transform of `est` to subscribed clients (if any)."""
        if not any(ch.has_sinks() for ch in self._channels.values()):
            return
        for topic, data in self._scene.messages(est, std_m):
            self._channels[topic].log(data, log_time=est.t_ns)

    def close(self) -> None:
        self._server.stop()
