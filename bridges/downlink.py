"""Estimates back to the vehicles as a standard message autopilots understand.

VISION_POSITION_ESTIMATE (id 102) is what ArduPilot and PX4 fuse as an external position
(x north, y east, z down, metres; covariance[0] = NaN: unknown). The message has no target
field: it is addressed by where it is sent. Send each vehicle's frame on the link (and to
the peer) that vehicle was heard on; on a shared broadcast link every vehicle hears all.
"""

from __future__ import annotations

import math

from bridges.mavlink import GCS_SYSTEM_ID, dialect, packer

# MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY: the component an external position comes from
VIO_COMPONENT_ID = 197


class DownlinkEncoder:
    """Packs estimates from the GCS, one sequence counter per encoder (optionally signed)."""

    def __init__(self, signing_key: bytes | None = None, signing_timestamp: int = 0) -> None:
        self._mav = packer(GCS_SYSTEM_ID, VIO_COMPONENT_ID, signing_key, 0, signing_timestamp)

    def encode_estimate(self, robot_id: int, x_m: float, y_m: float, t_ns: int) -> bytes:
        """One VISION_POSITION_ESTIMATE frame: x_m -> x (north), y_m -> y (east), z 0.

        robot_id is the vehicle it is meant for (the caller routes the frame to it).
        """
        del robot_id  # no target field in the message: routing is the caller's
        d = dialect()
        cov = [math.nan] + [0.0] * 20
        msg = d.MAVLink_vision_position_estimate_message(
            max(0, t_ns) // 1000, float(x_m), float(y_m), 0.0, 0.0, 0.0, 0.0, cov, 0
        )
        buf: bytes = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) & 0xFF
        return buf


def encode_estimate(robot_id: int, x_m: float, y_m: float, t_ns: int) -> bytes:
    """A single VISION_POSITION_ESTIMATE for `robot_id` (sequence 0; use DownlinkEncoder
    for a stream)."""
    return DownlinkEncoder().encode_estimate(robot_id, x_m, y_m, t_ns)
