"""Estimates back to the vehicles as a standard message autopilots understand.

VISION_POSITION_ESTIMATE (id 102) is what ArduPilot and PX4 fuse as an external position
(x north, y east, z down, metres; covariance[0] = NaN: unknown). The message has no target
field: a vehicle takes any it hears as its own. So `Downlink` sends each vehicle ITS OWN
estimate only, and only on the link and to the peer its last accepted frame came from
(`Ingest.route`): a vehicle that is down, or a source that never sent a valid frame (a
validly signed one when signing is on), gets nothing. The frames come from the ground
station's system id (255), component MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY; the frame's
system id is the sender's, as MAVLink defines it.

With a signing key every frame is signed: one signing stream per link (its own link_id and
sequence), timestamps from the receive clock, strictly increasing per stream, as receivers
that check replays require.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

from bridges import autopilot
from bridges.autopilot import Fix, GeoOrigin
from bridges.links import Peer
from bridges.mavlink import GCS_SYSTEM_ID, dialect, packer
from bridges.signing import timestamp_from_unix_ns
from dcl_gcs.errors import ConfigError

MESSAGES = ("vision", "odometry")

# MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY: the component an external position comes from
VIO_COMPONENT_ID = 197


class RouteLike(Protocol):
    @property
    def link(self) -> str: ...
    @property
    def peer(self) -> Peer: ...


class RouteSource(Protocol):
    """Where each vehicle can be reached (bridges.ingest.Ingest is one)."""

    def route(self, system_id: int, now_ns: int) -> RouteLike | None: ...


def _vision_position(mav: Any, x_m: float, y_m: float, z_m: float, t_ns: int) -> bytes:
    cov = [math.nan] + [0.0] * 20
    msg = dialect().MAVLink_vision_position_estimate_message(
        max(0, t_ns) // 1000, float(x_m), float(y_m), float(z_m), 0.0, 0.0, 0.0, cov, 0
    )
    buf: bytes = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return buf


class Downlink:
    """Each vehicle's own estimate, to where it was heard, signed when a key is given.

    message: "vision" (VISION_POSITION_ESTIMATE) or "odometry" (ODOMETRY); heartbeat_type
    "gcs" or "onboard" (the service's own HEARTBEAT); origin: sent to each vehicle as
    SET_GPS_GLOBAL_ORIGIN with the heartbeats (None: not sent).
    Counters: `sent` frames returned, `unroutable` estimates of vehicles with no live route,
    `non_finite` estimates skipped because a coordinate was NaN or infinite, `unbounded`
    those whose std is infinite (the ranges do not fix that robot: nothing to fuse)."""

    def __init__(
        self,
        routes: RouteSource,
        signing_key: bytes | None = None,
        system_id: int = GCS_SYSTEM_ID,
        component_id: int = VIO_COMPONENT_ID,
        message: str = "vision",
        heartbeat_type: str = "gcs",
        origin: GeoOrigin | None = None,
    ) -> None:
        if message not in MESSAGES:
            raise ConfigError(f"downlink message is one of {MESSAGES}, got {message!r}")
        self._routes = routes
        self._key = signing_key
        self._system_id = system_id
        self._component_id = component_id
        self._encode = autopilot.odometry if message == "odometry" else autopilot.vision_position
        self._heartbeat_type = heartbeat_type
        self._origin = origin
        self._packers: dict[str, Any] = {}
        self.sent = 0
        self.unroutable = 0
        self.non_finite = 0
        self.unbounded = 0

    def _packer(self, link: str) -> Any:
        mav = self._packers.get(link)
        if mav is None:
            link_id = len(self._packers) & 0xFF  # one signing stream per link
            mav = packer(self._system_id, self._component_id, self._key, link_id, 0)
            self._packers[link] = mav
        return mav

    def frames(
        self, estimate: Mapping[int, tuple[float, float, float]], t_ns: int
    ) -> list[tuple[str, Peer, bytes]]:
        """(link, peer, frame) to send for `estimate` (robot id -> x, y, z in metres) at
        receive time `t_ns`: one frame per vehicle with a live route, none for the others.

        t_ns is UNIX time in a live service: signing timestamps come from it, and receivers
        refuse timestamps far behind the ones they have seen."""
        out: list[tuple[str, Peer, bytes]] = []
        stamp = timestamp_from_unix_ns(t_ns)
        for robot_id, (x_m, y_m, z_m) in sorted(estimate.items()):
            route = self._routes.route(robot_id, t_ns)
            if route is None:
                self.unroutable += 1
                continue
            if not (math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(z_m)):
                self.non_finite += 1
                continue
            mav = self._stamped(route.link, stamp)
            out.append((route.link, route.peer, _vision_position(mav, x_m, y_m, z_m, t_ns)))
        self.sent += len(out)
        return out

    def _stamped(self, link: str, stamp: int) -> Any:
        mav = self._packer(link)
        if self._key is not None and mav.signing.timestamp < stamp:
            mav.signing.timestamp = stamp  # pymavlink adds 1 per frame after this
        return mav

    def fixes(
        self, fixes: Mapping[int, Fix], t_ns: int, routes: Mapping[int, RouteLike]
    ) -> list[tuple[str, Peer, bytes]]:
        """(link, peer, frame) for each vehicle's own `Fix` (robot id -> fix) at `t_ns`,
        to the route it has in `routes` (a snapshot of `RouteSource` routes)."""
        out: list[tuple[str, Peer, bytes]] = []
        stamp = timestamp_from_unix_ns(t_ns)
        for robot_id, fix in sorted(fixes.items()):
            route = routes.get(robot_id)
            if route is None:
                self.unroutable += 1
                continue
            if not all(map(math.isfinite, (fix.north_m, fix.east_m, fix.down_m))):
                self.non_finite += 1
                continue
            if fix.std_m is not None and not math.isfinite(fix.std_m):
                self.unbounded += 1
                continue
            mav = self._stamped(route.link, stamp)
            out.append((route.link, route.peer, self._encode(mav, fix, t_ns)))
        self.sent += len(out)
        return out

    def heartbeats(
        self, t_ns: int, routes: Mapping[int, RouteLike]
    ) -> list[tuple[str, Peer, bytes]]:
        """The service's HEARTBEAT, once to each address a live vehicle is heard on, and
        each vehicle its SET_GPS_GLOBAL_ORIGIN when an origin is configured."""
        out: list[tuple[str, Peer, bytes]] = []
        stamp = timestamp_from_unix_ns(t_ns)
        done: set[tuple[str, Peer]] = set()
        for robot_id, route in sorted(routes.items()):
            mav = self._stamped(route.link, stamp)
            if (route.link, route.peer) not in done:
                done.add((route.link, route.peer))
                out.append((route.link, route.peer, autopilot.heartbeat(mav, self._heartbeat_type)))
            if self._origin is not None:
                frame = autopilot.gps_origin(mav, robot_id, self._origin, t_ns)
                out.append((route.link, route.peer, frame))
        self.sent += len(out)
        return out


def encode_estimate(x_m: float, y_m: float, t_ns: int) -> bytes:
    """One unsigned VISION_POSITION_ESTIMATE from the GCS (x north, y east, z 0; sequence 0):
    what a vehicle receives, without routing (tests, frame sizes). Live frames come from
    `Downlink`, which routes and signs them."""
    return _vision_position(
        packer(GCS_SYSTEM_ID, VIO_COMPONENT_ID, None, 0, 0), x_m, y_m, 0.0, t_ns
    )
