"""The swarm emulator: UGVs and UAVs that send HEARTBEATs and DCL_RANGE over MAVLink.

Every node of a core scenario (dcl_gcs.scenario.make_scenario) is its own MAVLink system
(id first_system_id + node index); UAVs fly at uav_altitude_m, report it in ALTITUDE, and
range to every robot (the paper's emitter) with slant ranges. Ground truth goes out as
DCL_GROUND_TRUTH from its own system id (TRUTH_SYSTEM_ID), a separate stream for scoring.

`Swarm.datagrams` is a deterministic generator of timed datagrams (tests, benchmarks);
`run_emulator` sends them in real time over a link until `stop` is set.
"""

from __future__ import annotations

import asyncio
import heapq
import logging
import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bridges.mavlink import MAX_VEHICLE_ID, TRUTH_SYSTEM_ID, dialect, packer
from bridges.motion import Motion
from bridges.signing import timestamp_from_unix_ns
from dcl_gcs.errors import ConfigError
from dcl_gcs.scenario import Scenario, make_scenario

log = logging.getLogger(__name__)
NS = 1_000_000_000


@dataclass(frozen=True)
class EmulatorConfig:
    """formation/robots/side_m/radius_m/uav: as dcl_gcs.scenario.make_scenario (robots counts
    the UAV node; uav places the first UAV); uavs: how many UAVs (0: none; more than one
    takes the next nodes farthest from the centroid). noise_std_m: Gaussian range noise (also
    the std each report states). rate_hz: range reports per vehicle per second. loss_pct:
    frames dropped at random (sequence numbers still advance). latency_ms, jitter_ms: delay
    of each datagram, latency + U(0, jitter). motion/speed_m_s: see bridges.motion.
    report_altitude: False leaves out the UAVs' ALTITUDE (a receiver then sees raw slant).
    gateways: 0 (every node its own MAVLink system, at most 249) or how many gateways carry
    the robots' ranges as DCL_RANGE_BATCH with node ids from first_node_id (bridges.gateways)."""

    formation: str = "lattice"
    robots: int = 25
    side_m: float = 1.0
    radius_m: float = 0.4
    uav: str | int | tuple[float, float] = "boundary"
    uavs: int = 1
    noise_std_m: float = 0.0
    rate_hz: float = 10.0
    heartbeat_hz: float = 1.0
    loss_pct: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    motion: str = "none"
    speed_m_s: float = 0.0
    uav_altitude_m: float = 0.0
    signing_key: bytes | None = None
    seed: int = 0
    truth: bool = True
    report_altitude: bool = True
    truth_hz: float = 1.0
    first_system_id: int = 1
    max_datagram_bytes: int = 1200
    gateways: int = 0
    first_node_id: int = 1000

    def __post_init__(self) -> None:
        for name in ("rate_hz", "heartbeat_hz", "truth_hz"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        if not 0.0 <= self.loss_pct < 100.0:
            raise ConfigError(f"packet loss must be in [0, 100) %, got {self.loss_pct}")
        for name in ("latency_ms", "jitter_ms", "uav_altitude_m"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"{name} must be >= 0, got {v}")
        if self.uavs < 0:
            raise ConfigError(f"number of UAVs must be >= 0, got {self.uavs}")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ConfigError(f"a signing key is 32 bytes, got {len(self.signing_key)}")
        if not 1 <= self.first_system_id <= MAX_VEHICLE_ID:
            raise ConfigError(f"first system id must be in 1..{MAX_VEHICLE_ID}")
        if self.gateways < 0:
            raise ConfigError(f"number of gateways must be >= 0, got {self.gateways}")
        if self.max_datagram_bytes < 300:
            raise ConfigError("max datagram size must be at least 300 bytes")

    def scenario(self) -> Scenario:
        emitter = self.uav if self.uavs > 0 else "none"
        return make_scenario(
            formation=self.formation,
            n_robots=self.robots,
            side_m=self.side_m,
            radius_m=self.radius_m,
            noise_std_m=self.noise_std_m,
            emitter=emitter,
            seed=self.seed,
        )


@dataclass(frozen=True)
class TimedDatagram:
    """Bytes due on the wire at t_ns (the generator's clock)."""

    t_ns: int
    data: bytes


@dataclass
class EmulatorStats:
    """What the emulator sent; dropped_by_system counts frames lost on purpose per sender."""

    ticks: int = 0
    datagrams: int = 0
    bytes: int = 0
    frames: int = 0
    dropped: int = 0
    heartbeats: int = 0
    ranges: int = 0
    truth: int = 0
    dropped_by_system: Counter[int] = field(default_factory=Counter)
    duration_s: float = 0.0
    max_lag_ms: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "ticks": self.ticks,
            "datagrams": self.datagrams,
            "bytes": self.bytes,
            "frames": self.frames,
            "dropped": self.dropped,
            "heartbeats": self.heartbeats,
            "ranges": self.ranges,
            "truth": self.truth,
            "duration_s": round(self.duration_s, 3),
            "max_lag_ms": round(self.max_lag_ms, 3),
        }


def pick_uavs(scenario: Scenario, count: int) -> list[int]:
    """Node indices of the UAVs: the scenario's emitter first, then the farthest from the
    centroid (lowest index on ties)."""
    if count <= 0 or scenario.emitter is None:
        return []
    dist = np.linalg.norm(scenario.truth_m - scenario.truth_m.mean(axis=0), axis=1)
    order = [int(k) for k in np.lexsort((np.arange(dist.size), -dist))]
    rest = [k for k in order if k != scenario.emitter]
    if count > scenario.n_nodes:
        raise ConfigError(f"{count} UAVs but only {scenario.n_nodes} nodes")
    return [scenario.emitter, *rest[: count - 1]]


class Swarm:
    """The emulated vehicles and their MAVLink state.

    signing_t0_unix_ns: wall time the signing timestamps start from (deterministic if given).
    """

    def __init__(self, config: EmulatorConfig, signing_t0_unix_ns: int = 0) -> None:
        self.config = config
        self.scenario = config.scenario()
        n = self.scenario.n_nodes
        if config.first_system_id + n - 1 > MAX_VEHICLE_ID:
            raise ConfigError(
                f"{n} nodes from system id {config.first_system_id} pass the last vehicle id "
                f"{MAX_VEHICLE_ID}"
            )
        self.system_ids = np.arange(n) + config.first_system_id
        self.uav_nodes = pick_uavs(self.scenario, config.uavs)
        self.is_uav = np.zeros(n, dtype=bool)
        self.is_uav[self.uav_nodes] = True
        self.altitude_m = np.where(self.is_uav, config.uav_altitude_m, 0.0)
        rng = self.scenario.rng
        self._rng_noise = rng("emu-noise")
        self._rng_loss = rng("emu-loss")
        self._rng_jitter = rng("emu-jitter")
        self._phase_s = rng("emu-phase").uniform(0.0, 1.0 / config.rate_hz, size=n)
        self.motion = Motion(config.motion, self.scenario.truth_m, config.speed_m_s, rng("walk"))
        ts = timestamp_from_unix_ns(signing_t0_unix_ns)
        key = config.signing_key
        self._mavs = [packer(int(s), 1, key, 0, ts) for s in self.system_ids]
        self._truth_mav = packer(TRUTH_SYSTEM_ID, 1, key, 0, ts)
        self._hb_every = max(1, round(config.rate_hz / config.heartbeat_hz))
        self._truth_every = max(1, round(config.rate_hz / config.truth_hz))
        self._d = dialect()
        self.stats = EmulatorStats()

    # -- frames -----------------------------------------------------------------------------
    def _pack(self, k: int, msg: Any, out: list[bytes], droppable: bool = True) -> None:
        mav = self._mavs[k] if k >= 0 else self._truth_mav
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        st = self.stats
        if (
            droppable
            and self.config.loss_pct > 0
            and (self._rng_loss.random() * 100.0 < self.config.loss_pct)
        ):
            st.dropped += 1
            st.dropped_by_system[mav.srcSystem] += 1
            return
        st.frames += 1
        out.append(buf)

    def heartbeat(self, k: int, out: list[bytes], droppable: bool = True) -> None:
        d = self._d
        mav_type = d.MAV_TYPE_QUADROTOR if self.is_uav[k] else d.MAV_TYPE_GROUND_ROVER
        msg = d.MAVLink_heartbeat_message(
            mav_type, d.MAV_AUTOPILOT_GENERIC, 0, 0, d.MAV_STATE_ACTIVE, 3
        )
        self._pack(k, msg, out, droppable)
        self.stats.heartbeats += 1

    def _chunk(self, frames: list[bytes]) -> list[bytes]:
        limit = self.config.max_datagram_bytes
        out: list[bytes] = []
        cur: list[bytes] = []
        size = 0
        for f in frames:
            if cur and size + len(f) > limit:
                out.append(b"".join(cur))
                cur, size = [], 0
            cur.append(f)
            size += len(f)
        if cur:
            out.append(b"".join(cur))
        return out

    def tick(self, k: int) -> list[tuple[int, bytes]]:
        """The datagrams of tick k as (send time ns from start, bytes), before delays."""
        cfg = self.config
        t_s = k / cfg.rate_hz
        t_us = round(t_s * 1e6)
        pos = self.motion.at(t_s)
        n = pos.shape[0]
        diff = pos[:, None, :] - pos[None, :, :]
        horiz = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
        adj = horiz <= cfg.radius_m
        adj[self.is_uav, :] = True
        np.fill_diagonal(adj, False)
        src, dst = np.nonzero(adj)
        dh = self.altitude_m[src] - self.altitude_m[dst]
        slant = np.sqrt(horiz[src, dst] ** 2 + dh**2)
        if cfg.noise_std_m > 0:
            slant = np.maximum(slant + self._rng_noise.normal(0.0, cfg.noise_std_m, slant.size), 0)
        starts = np.searchsorted(src, np.arange(n + 1))
        d = self._d
        std = float(cfg.noise_std_m)
        uwb = d.DCL_RANGE_SENSOR_UWB
        sids = self.system_ids
        out: list[tuple[int, bytes]] = []
        heartbeat_tick = k % self._hb_every == 0
        for i in range(n):
            frames: list[bytes] = []
            if heartbeat_tick:  # the very first is never dropped: loss counts need a start
                self.heartbeat(i, frames, droppable=k > 0)
            if self.is_uav[i] and cfg.report_altitude:
                a = float(self.altitude_m[i])
                nan = float("nan")
                self._pack(i, d.MAVLink_altitude_message(t_us, a, nan, a, a, nan, nan), frames)
            for e in range(starts[i], starts[i + 1]):
                msg = d.MAVLink_dcl_range_message(
                    t_us, float(slant[e]), std, int(sids[dst[e]]), uwb
                )
                self._pack(i, msg, frames)
            self.stats.ranges += int(starts[i + 1] - starts[i])
            send_ns = round((t_s + float(self._phase_s[i])) * NS)
            out.extend((send_ns, dg) for dg in self._chunk(frames))
        if cfg.truth and k % self._truth_every == 0:
            frames = []
            for i in range(n):
                msg = d.MAVLink_dcl_ground_truth_message(
                    t_us,
                    float(pos[i, 0]),
                    float(pos[i, 1]),
                    float(self.altitude_m[i]),
                    int(sids[i]),
                )
                self._pack(-1, msg, frames, droppable=False)
            self.stats.truth += n
            out.extend((round(t_s * NS), dg) for dg in self._chunk(frames))
        self.stats.ticks += 1
        return out

    def goodbye(self) -> list[bytes]:
        """One undropped HEARTBEAT per vehicle, so a receiver sees every earlier loss."""
        frames: list[bytes] = []
        for i in range(len(self._mavs)):
            self.heartbeat(i, frames, droppable=False)
        return self._chunk(frames)

    def _delay_ns(self) -> int:
        cfg = self.config
        j = self._rng_jitter.uniform(0.0, cfg.jitter_ms) if cfg.jitter_ms > 0 else 0.0
        return round((cfg.latency_ms + float(j)) * 1e6)

    def datagrams(self, duration_s: float | None, t0_ns: int = 0) -> Iterator[TimedDatagram]:
        """Timed datagrams in delivery order, for duration_s (None: forever), then goodbye.

        Delivery = send time + latency + U(0, jitter); t0_ns offsets every time.
        """
        heap: list[tuple[int, int, bytes]] = []
        order = 0
        k = 0
        dt_ns = NS / self.config.rate_hz
        while duration_s is None or k / self.config.rate_hz < duration_s:
            for send_ns, data in self.tick(k):
                heapq.heappush(heap, (t0_ns + send_ns + self._delay_ns(), order, data))
                order += 1
            k += 1
            horizon = t0_ns + int(k * dt_ns)  # later ticks send nothing before this
            while heap and heap[0][0] < horizon:
                t, _, data = heapq.heappop(heap)
                yield self._count(TimedDatagram(t, data))
        end_ns = t0_ns + int(k * dt_ns)
        while heap:
            t, _, data = heapq.heappop(heap)
            end_ns = max(end_ns, t)
            yield self._count(TimedDatagram(t, data))
        for data in self.goodbye():
            yield self._count(TimedDatagram(end_ns, data))

    def _count(self, dg: TimedDatagram) -> TimedDatagram:
        self.stats.datagrams += 1
        self.stats.bytes += len(dg.data)
        return dg


def make_swarm(config: EmulatorConfig, signing_t0_unix_ns: int = 0) -> Swarm:
    """A Swarm of MAVLink vehicles, or a GatewaySwarm when config.gateways > 0."""
    if config.gateways > 0:
        from bridges.gateways import GatewaySwarm

        return GatewaySwarm(config, signing_t0_unix_ns)
    return Swarm(config, signing_t0_unix_ns)


async def run_emulator(
    config: EmulatorConfig,
    url: str,
    stop: asyncio.Event,
    duration_s: float | None = None,
) -> EmulatorStats:
    """Send the swarm's datagrams in real time to `url` until `stop` is set (or duration_s
    passes); ends with a goodbye HEARTBEAT per vehicle. Returns what was sent."""
    from bridges.links import open_link

    swarm = make_swarm(config, signing_t0_unix_ns=time.time_ns())
    link = await open_link(url, lambda data, name, peer: None)
    t0 = time.monotonic_ns()
    st = swarm.stats
    sent_since_yield = 0
    try:
        for dg in swarm.datagrams(duration_s, t0_ns=t0):
            if stop.is_set():
                break
            wait_ns = dg.t_ns - time.monotonic_ns()
            while wait_ns > 0 and not stop.is_set():
                await asyncio.sleep(min(wait_ns / NS, 0.05))
                wait_ns = dg.t_ns - time.monotonic_ns()
                sent_since_yield = 0
            if stop.is_set():
                break
            lag_ms = -wait_ns / 1e6
            if lag_ms > st.max_lag_ms:
                st.max_lag_ms = lag_ms
            link.send(dg.data)
            sent_since_yield += 1
            if sent_since_yield >= 64:  # stay responsive when running behind
                await asyncio.sleep(0)
                sent_since_yield = 0
        if stop.is_set():
            for data in swarm.goodbye():
                link.send(data)
                st.datagrams += 1
                st.bytes += len(data)
        await asyncio.sleep(0)
    finally:
        st.duration_s = (time.monotonic_ns() - t0) / NS
        await link.close()
    log.info("emulator sent %s", st.as_dict())
    return st
