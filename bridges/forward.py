"""Vehicle traffic relayed to other ground stations (`--forward URL`), without echo loops.

`Relay.frames(data)` takes what the service accepted from a vehicle (a datagram holding a
valid frame, or a stream's complete frames) and returns the frames to relay, one by one:
- only CRC-valid frames of vehicle system ids (1..249): never a ground station's (255 and
  the like), so another GCS's own traffic, or ours, is not sent around;
- never a frame relayed or made here (`remember`) within the last `window_ns` (same
  bytes, at most `memory` of them): a frame that comes back through a loop (a GCS
  forwarding to our links again) stops here. The window is short because a vehicle's own
  identical frames (the same payload once its 8-bit sequence wraps) are not echoes.
What the other stations send back is not relayed to the vehicles (the relay is one-way).

`MapPositions` packs each estimate as GLOBAL_POSITION_INT from that vehicle's own system id
(component MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY), so a normal map shows the swarm.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

from bridges import autopilot
from bridges.autopilot import Fix, GeoOrigin
from bridges.codec import ScanCounts, scan
from bridges.mavlink import MAX_VEHICLE_ID, packer

VIO_COMPONENT_ID = 197


class Relay:
    """Counters: `relayed`, `echoes` (frames seen again), `not_vehicle` (GCS and other ids)."""

    def __init__(self, memory: int = 4096, window_ns: int = 2_000_000_000) -> None:
        self._seen: OrderedDict[bytes, int] = OrderedDict()  # frame -> when, oldest first
        self._memory = memory
        self._window_ns = window_ns
        self.relayed = 0
        self.echoes = 0
        self.not_vehicle = 0

    def remember(self, frame: bytes, t_ns: int) -> None:
        """A frame sent at `t_ns` (relayed, or made here such as a map position): should it
        come back within the window, it is not relayed again."""
        self._seen[frame] = t_ns
        self._seen.move_to_end(frame)
        oldest = t_ns - self._window_ns
        while self._seen and (
            len(self._seen) > self._memory or next(iter(self._seen.values())) < oldest
        ):
            self._seen.popitem(last=False)

    def frames(self, data: bytes, t_ns: int) -> list[bytes]:
        """The frames of `data` (received at `t_ns`, a monotonic clock) to relay."""
        found, _ = scan(data, ScanCounts(), final=True)
        out = []
        for f in found:
            if not 1 <= f.system_id <= MAX_VEHICLE_ID:
                self.not_vehicle += 1
                continue
            seen = self._seen.get(f.raw)
            if seen is not None and t_ns - seen <= self._window_ns:
                self.echoes += 1
                continue
            self.remember(f.raw, t_ns)
            out.append(f.raw)
        self.relayed += len(out)
        return out


class MapPositions:
    """GLOBAL_POSITION_INT frames of estimates around `origin`, one packer per vehicle."""

    def __init__(self, origin: GeoOrigin, start_ns: int = 0) -> None:
        self.origin = origin
        self._start_ns = start_ns
        self._packers: dict[int, Any] = {}

    def frame(self, robot_id: int, fix: Fix, t_ns: int) -> bytes | None:
        """The frame for `robot_id` (None for an id that is no MAVLink vehicle)."""
        if not 1 <= robot_id <= MAX_VEHICLE_ID:
            return None
        mav = self._packers.get(robot_id)
        if mav is None:
            mav = self._packers[robot_id] = packer(robot_id, VIO_COMPONENT_ID)
        boot_ms = max(0, t_ns - self._start_ns) // 1_000_000
        return autopilot.global_position(mav, fix, self.origin, boot_ms)
