"""Emulated swarms beyond 249 vehicles: robots are UWB nodes whose ranges reach the ground
station through a few gateways (DCL_RANGE_BATCH, 32-bit node ids, 12 ranges a frame).

Identity (see `bridges.ingest.robot_id`): UAV j is a MAVLink vehicle of system id
first_system_id + j and uses it as its node id (HEARTBEAT, ALTITUDE of its own); gateway g is
system id first_system_id + uavs + g (an onboard controller, not a robot); every other robot
is node first_node_id + its scenario index. Robot k's ranges go through gateway k mod
gateways. Neighbours come from a k-d tree (no n x n array), so 10,000 robots fit.

A gateway spreads each tick's datagrams evenly over the tick (a burst of thousands of
datagrams would overflow a receive buffer). Ground truth goes out as DCL_NODE_TRUTH_BATCH
from TRUTH_SYSTEM_ID.
"""

from __future__ import annotations

import numpy as np

from bridges.emulator import NS, EmulatorConfig, EmulatorStats, Swarm, pick_uavs
from bridges.mavlink import MAX_VEHICLE_ID, TRUTH_SYSTEM_ID, dialect, packer
from bridges.motion import Motion
from bridges.signing import timestamp_from_unix_ns
from dcl_gcs.errors import ConfigError
from dcl_gcs.graph import unit_disk_pairs

RANGES_PER_FRAME = 12
TRUTH_PER_FRAME = 15
MAX_NODE_ID = 2**32 - 1


def neighbour_pairs(pos_m: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Directed pairs (src, dst) of distinct nodes within radius_m, sorted by (src, dst).

    pos_m: (n, 2). Returns two (m,) int64 arrays (both directions of every pair)."""
    i, j = unit_disk_pairs(pos_m, radius_m)
    src = np.concatenate([i, j])
    dst = np.concatenate([j, i])
    order = np.lexsort((dst, src))
    return src[order], dst[order]


class GatewaySwarm(Swarm):
    """A swarm whose ground robots report through `config.gateways` gateways."""

    def __init__(self, config: EmulatorConfig, signing_t0_unix_ns: int = 0) -> None:
        if config.gateways < 1:
            raise ConfigError("a gateway swarm needs at least one gateway")
        self.config = config
        self.scenario = config.scenario()
        n = self.scenario.n_nodes
        self.uav_nodes = pick_uavs(self.scenario, config.uavs)
        n_uav = len(self.uav_nodes)
        last_sys = config.first_system_id + n_uav + config.gateways - 1
        if last_sys > MAX_VEHICLE_ID:
            raise ConfigError(
                f"{n_uav} UAVs and {config.gateways} gateways from system id "
                f"{config.first_system_id} pass the last vehicle id {MAX_VEHICLE_ID}"
            )
        if config.first_node_id <= last_sys or config.first_node_id + n - 1 > MAX_NODE_ID:
            raise ConfigError(
                f"node ids must start after the system ids ({last_sys}) and stay 32-bit, "
                f"got first node id {config.first_node_id}"
            )
        self.is_uav = np.zeros(n, dtype=bool)
        self.is_uav[self.uav_nodes] = True
        self.system_ids = np.arange(n, dtype=np.int64) + config.first_node_id  # node ids
        for j, k in enumerate(self.uav_nodes):
            self.system_ids[k] = config.first_system_id + j
        self.gateway_of = np.arange(n) % config.gateways
        self.altitude_m = np.where(self.is_uav, config.uav_altitude_m, 0.0)
        rng = self.scenario.rng
        self._rng_noise = rng("emu-noise")
        self._rng_loss = rng("emu-loss")
        self._rng_jitter = rng("emu-jitter")
        self._phase_s = rng("emu-phase").uniform(0.0, 1.0 / config.rate_hz, size=config.gateways)
        self.motion = Motion(config.motion, self.scenario.truth_m, config.speed_m_s, rng("walk"))
        ts = timestamp_from_unix_ns(signing_t0_unix_ns)
        key = config.signing_key
        # packers: the UAVs first (index j), then the gateways (index n_uav + g)
        first = config.first_system_id
        self._mavs = [packer(first + m, 1, key, 0, ts) for m in range(n_uav + config.gateways)]
        self._truth_mav = packer(TRUTH_SYSTEM_ID, 1, key, 0, ts)
        self._n_uav = n_uav
        self._hb_every = max(1, round(config.rate_hz / config.heartbeat_hz))
        self._truth_every = max(1, round(config.rate_hz / config.truth_hz))
        self._d = dialect()
        self.stats = EmulatorStats()

    def heartbeat(self, k: int, out: list[bytes], droppable: bool = True) -> None:
        """k: packer index (a UAV below the number of UAVs, else a gateway)."""
        d = self._d
        mav_type = d.MAV_TYPE_QUADROTOR if k < self._n_uav else d.MAV_TYPE_ONBOARD_CONTROLLER
        msg = d.MAVLink_heartbeat_message(
            mav_type, d.MAV_AUTOPILOT_GENERIC, 0, 0, d.MAV_STATE_ACTIVE, 3
        )
        self._pack(k, msg, out, droppable)
        self.stats.heartbeats += 1

    def _ranges(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(src, dst, slant range) of every range this tick, sorted by (src, dst)."""
        cfg = self.config
        src, dst = neighbour_pairs(pos, cfg.radius_m)
        n = pos.shape[0]
        if self.uav_nodes:  # a UAV ranges to every robot (the paper's emitter)
            u = np.repeat(np.asarray(self.uav_nodes, dtype=np.int64), n)
            t = np.tile(np.arange(n, dtype=np.int64), len(self.uav_nodes))
            keep = u != t
            src = np.concatenate([src, u[keep]])
            dst = np.concatenate([dst, t[keep]])
            src, dst = np.unique(np.column_stack([src, dst]), axis=0).T
        horiz = np.linalg.norm(pos[src] - pos[dst], axis=1)
        dh = self.altitude_m[src] - self.altitude_m[dst]
        slant = np.sqrt(horiz**2 + dh**2)
        if cfg.noise_std_m > 0:
            slant = np.maximum(slant + self._rng_noise.normal(0.0, cfg.noise_std_m, slant.size), 0)
        return src, dst, slant

    def tick(self, k: int) -> list[tuple[int, bytes]]:
        """The datagrams of tick k as (send time ns from start, bytes), before delays."""
        cfg = self.config
        d = self._d
        t_s = k / cfg.rate_hz
        t_us = round(t_s * 1e6)
        pos = self.motion.at(t_s)
        src, dst, slant = self._ranges(pos)
        ids = self.system_ids
        std = float(cfg.noise_std_m)
        uwb = d.DCL_RANGE_SENSOR_UWB
        zeros = [0] * RANGES_PER_FRAME
        out: list[tuple[int, bytes]] = []
        heartbeat_tick = k % self._hb_every == 0
        gw = self.gateway_of[src]
        for m in range(self._n_uav):  # the UAVs speak for themselves: heartbeat, altitude
            frames: list[bytes] = []
            if heartbeat_tick:
                self.heartbeat(m, frames, droppable=k > 0)
            if cfg.report_altitude:
                a = float(self.altitude_m[self.uav_nodes[m]])
                nan = float("nan")
                self._pack(m, d.MAVLink_altitude_message(t_us, a, nan, a, a, nan, nan), frames)
            out.extend((round(t_s * NS), dg) for dg in self._chunk(frames))
        for g in range(cfg.gateways):
            m = self._n_uav + g
            frames = []
            if heartbeat_tick:
                self.heartbeat(m, frames, droppable=k > 0)
            sel = np.flatnonzero(gw == g)
            a_ids = ids[src[sel]].tolist()
            b_ids = ids[dst[sel]].tolist()
            z = slant[sel].tolist()
            for lo in range(0, len(a_ids), RANGES_PER_FRAME):
                c = min(RANGES_PER_FRAME, len(a_ids) - lo)
                pad = zeros[c:]
                msg = d.MAVLink_dcl_range_batch_message(
                    t_us,
                    zeros,
                    a_ids[lo : lo + c] + pad,
                    b_ids[lo : lo + c] + pad,
                    z[lo : lo + c] + pad,
                    [std] * c + pad,
                    c,
                    uwb,
                )
                self._pack(m, msg, frames)
            self.stats.ranges += len(a_ids)
            dgs = self._chunk(frames)
            start_s = t_s + float(self._phase_s[g])
            span_s = 1.0 / cfg.rate_hz
            out.extend(
                (round((start_s + span_s * q / len(dgs)) * NS), dg) for q, dg in enumerate(dgs)
            )
        if cfg.truth and k % self._truth_every == 0:
            out.extend((round(t_s * NS), dg) for dg in self._chunk(self._truth(t_us, pos)))
        self.stats.ticks += 1
        return out

    def _truth(self, t_us: int, pos: np.ndarray) -> list[bytes]:
        d = self._d
        n = pos.shape[0]
        ids = self.system_ids.tolist()
        xs, ys = pos[:, 0].tolist(), pos[:, 1].tolist()
        zs = self.altitude_m.tolist()
        zeros = [0] * TRUTH_PER_FRAME
        frames: list[bytes] = []
        for lo in range(0, n, TRUTH_PER_FRAME):
            c = min(TRUTH_PER_FRAME, n - lo)
            pad = zeros[c:]
            hi = lo + c
            msg = d.MAVLink_dcl_node_truth_batch_message(
                t_us, ids[lo:hi] + pad, xs[lo:hi] + pad, ys[lo:hi] + pad, zs[lo:hi] + pad, c
            )
            self._pack(-1, msg, frames, droppable=False)
        self.stats.truth += n
        return frames
