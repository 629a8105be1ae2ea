"""The MAVLink messages an autopilot needs to fuse an external position (see docs/AUTOPILOTS.md).

- VISION_POSITION_ESTIMATE (102) or ODOMETRY (331): the vehicle's own position in the
  swarm's local NED frame, its covariance from the per-robot std, and `reset_counter`;
- HEARTBEAT (0) of the service (type GCS or onboard controller), 1 Hz: ArduPilot's GCS
  failsafe wants one;
- SET_GPS_GLOBAL_ORIGIN (48): where the local frame sits on Earth (ArduPilot without GPS
  uses no position before it has one);
- GLOBAL_POSITION_INT (33): an estimate as a map position around that origin, for other
  ground stations (`--forward`).

Orientation is not measured: the attitude fields are zero (quaternion identity) with a
variance of pi^2, so an autopilot must take its yaw elsewhere (PX4 EKF2_EV_CTRL without
the yaw bit, ArduPilot EK3_SRC1_YAW = compass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bridges.mavlink import dialect

EARTH_RADIUS_M = 6_378_137.0
ATTITUDE_VAR = math.pi**2  # orientation unknown
MAV_TYPES = {"gcs": 6, "onboard": 18}  # MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_FRAME_LOCAL_FRD = 20
MAV_FRAME_BODY_FRD = 12
MAV_ESTIMATOR_TYPE_VISION = 2


@dataclass(frozen=True)
class Fix:
    """One vehicle's position for its autopilot: local NED metres, std_m the horizontal
    position std (m; None: unknown), down_std_m that of z, reset_counter as the frame's."""

    north_m: float
    east_m: float
    down_m: float
    std_m: float | None
    reset_counter: int
    down_std_m: float = 0.5


@dataclass(frozen=True)
class GeoOrigin:
    """Where the local frame's origin is: WGS-84 degrees and metres above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def to_geo(self, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m) of a local NED point (flat Earth: fine over kilometres)."""
        lat = self.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(
            east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))
        )
        return lat, lon, self.alt_m - down_m


def covariance(fix: Fix) -> list[float]:
    """The 21 upper-triangle entries of the 6x6 pose covariance (x, y, z, roll, pitch, yaw);
    [0] NaN when the position std is unknown, as MAVLink says."""
    cov = [0.0] * 21
    if fix.std_m is None:
        cov[0] = math.nan
        return cov
    var_xy = fix.std_m**2 / 2.0  # std_m = sqrt(trace) of the 2x2 covariance
    cov[0] = cov[6] = var_xy
    cov[11] = fix.down_std_m**2
    cov[15] = cov[18] = cov[20] = ATTITUDE_VAR
    return cov


def _pack(mav: Any, msg: Any) -> bytes:
    buf: bytes = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return buf


def vision_position(mav: Any, fix: Fix, t_ns: int) -> bytes:
    msg = dialect().MAVLink_vision_position_estimate_message(
        max(0, t_ns) // 1000,
        float(fix.north_m),
        float(fix.east_m),
        float(fix.down_m),
        0.0,
        0.0,
        0.0,
        covariance(fix),
        fix.reset_counter & 0xFF,
    )
    return _pack(mav, msg)


def odometry(mav: Any, fix: Fix, t_ns: int) -> bytes:
    nan = math.nan
    vel_cov = [nan] + [0.0] * 20
    msg = dialect().MAVLink_odometry_message(
        max(0, t_ns) // 1000,
        MAV_FRAME_LOCAL_FRD,
        MAV_FRAME_BODY_FRD,
        float(fix.north_m),
        float(fix.east_m),
        float(fix.down_m),
        [1.0, 0.0, 0.0, 0.0],
        nan,
        nan,
        nan,
        nan,
        nan,
        nan,
        covariance(fix),
        vel_cov,
        fix.reset_counter & 0xFF,
        MAV_ESTIMATOR_TYPE_VISION,
        0,
    )
    return _pack(mav, msg)


def heartbeat(mav: Any, kind: str) -> bytes:
    msg = dialect().MAVLink_heartbeat_message(
        MAV_TYPES[kind], MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3
    )
    return _pack(mav, msg)


def gps_origin(mav: Any, target_system: int, origin: GeoOrigin, t_ns: int) -> bytes:
    msg = dialect().MAVLink_set_gps_global_origin_message(
        target_system,
        round(origin.lat_deg * 1e7),
        round(origin.lon_deg * 1e7),
        round(origin.alt_m * 1000),
        max(0, t_ns) // 1000,
    )
    return _pack(mav, msg)


def global_position(mav: Any, fix: Fix, origin: GeoOrigin, boot_ms: int) -> bytes:
    lat, lon, alt = origin.to_geo(fix.north_m, fix.east_m, fix.down_m)
    msg = dialect().MAVLink_global_position_int_message(
        boot_ms & 0xFFFFFFFF,
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        round(-fix.down_m * 1000),
        0,
        0,
        0,
        65535,  # heading unknown
    )
    return _pack(mav, msg)
