"""A swarm frame an autopilot can use: gauge-fixed, NED, metres, without jumps.

The engine's estimate lives in an arbitrary frame: ranges say nothing about where the swarm
is, which way it faces, or its mirror image, and the solver's frame may drift between
ticks. `SwarmFrame` turns each tick's estimate into a stable local NED frame (x north,
y east, z down; metres), defined by what the user has, in this order:

1. anchors (`--anchor ID:N,E`, two or more robots with known positions): the best rigid
   fit of the anchors' estimates onto their known positions. Three anchors not on one
   line also fix the mirror; with two, the mirror is unknown (`mirror_known` False) and is
   taken from the previous tick (proper, det +1 of the engine's frame, at the first);
2. positions the vehicles report of themselves (`reported_ne`, e.g. a UAV's
   LOCAL_POSITION_NED from its own GPS or optical flow) count as anchors of that tick; a
   single one places the convention below at its reported position ("uav");
3. else the convention: the UAV (else the lowest robot id) at the origin, north towards a
   named robot (`toward_id`, else the lowest other id).

A vehicle that fuses this very downlink reports our own estimate back: never use its
reports as anchors (the frame would anchor itself and its drift would go unseen).

Free choices (the mirror with fewer than three anchors) are made to match the previous
tick's output, so that the frame does not flip. z is minus the altitude the vehicle
reports (0 without). `reset_counter` goes up whenever the frame must jump: a new engine
epoch (reset, method change), a change of basis (anchors appear or vanish), or a rigid
move of the whole swarm between two ticks beyond `max_step_m` / `max_turn_rad` (what a
reference-frame jump looks like to an autopilot, which must then reset its offsets).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from dcl_gcs.errors import ConfigError
from dcl_gcs.events import Estimate

COLLINEAR_RATIO = 1e-3  # smaller/larger singular value of the anchors' spread: "on a line"


@dataclass(frozen=True)
class Anchor:
    """A robot whose position is known: north_m, east_m in the swarm frame."""

    robot_id: int
    north_m: float
    east_m: float


def parse_anchor(text: str) -> Anchor:
    """`ID:N,E` (e.g. `3:0,1.5`) -> Anchor."""
    try:
        rid, coords = text.split(":", 1)
        n, e = coords.split(",")
        anchor = Anchor(int(rid), float(n), float(e))
    except ValueError:
        raise ConfigError(f"an anchor is ID:NORTH,EAST (metres), got {text!r}") from None
    if not (math.isfinite(anchor.north_m) and math.isfinite(anchor.east_m)):
        raise ConfigError(f"anchor {text!r}: coordinates must be finite")
    return anchor


@dataclass(frozen=True)
class FrameSpec:
    """How the frame is defined (see the module docstring)."""

    anchors: tuple[Anchor, ...] = ()
    toward_id: int | None = None
    max_step_m: float = 0.5
    max_turn_rad: float = 0.2

    def __post_init__(self) -> None:
        ids = [a.robot_id for a in self.anchors]
        if len(self.anchors) == 1:
            raise ConfigError("one anchor fixes no heading: give two or more (or none)")
        if len(set(ids)) != len(ids):
            raise ConfigError("each anchor robot may be given once")
        if len(self.anchors) >= 2:
            pts = np.array([(a.north_m, a.east_m) for a in self.anchors])
            if np.ptp(pts, axis=0).max() <= 0.0:
                raise ConfigError("the anchors must not all sit at one point")
        if not (self.max_step_m > 0 and self.max_turn_rad > 0):
            raise ConfigError("max_step_m and max_turn_rad must be positive")


@dataclass(frozen=True)
class FramedEstimate:
    """A tick's estimate in the swarm frame.

    robot_ids: (n,); ned_m: (n, 3) north, east, down in metres; std_m: (n,) position std
    (m, inf where unbounded; None if not assessed); basis: "anchors" or "convention";
    reset_counter: increments at each frame jump (0..255 wraps on the wire);
    rotation (2, 2), translation_m (2,): the engine's plane to (north, east), ne = R p + t."""

    t_ns: int
    robot_ids: tuple[int, ...]
    ned_m: np.ndarray
    std_m: np.ndarray | None
    reset_counter: int
    basis: str
    mirror_known: bool
    uav_ids: tuple[int, ...] = field(default=())
    rotation: np.ndarray = field(default_factory=lambda: np.eye(2))
    translation_m: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def position(self, robot_id: int) -> tuple[float, float, float] | None:
        try:
            k = self.robot_ids.index(robot_id)
        except ValueError:
            return None
        n, e, d = self.ned_m[k]
        return float(n), float(e), float(d)


def _fit(src: np.ndarray, dst: np.ndarray, det: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Rigid (R, t) with dst ~ src @ R.T + t; det +1/-1 forces (no) mirror, None: free.
    src, dst: (k, 2)."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - ms).T @ (dst - md))
    d = np.eye(2)
    if det is not None and np.sign(np.linalg.det(u @ vt)) != det:
        d[1, 1] = -1.0
    r = (u @ d @ vt).T
    return r, md - ms @ r.T


def _angle(r: np.ndarray) -> float:
    return abs(math.atan2(r[1, 0], r[0, 0]))


class SwarmFrame:
    """Per-tick state of the frame; `update` each tick, `reset` to force a jump."""

    def __init__(self, spec: FrameSpec | None = None) -> None:
        self.spec = spec or FrameSpec()
        self.reset_counter = 0
        self._prev: dict[int, np.ndarray] = {}
        self._basis: str | None = None
        self._epoch: int | None = None
        self._det = 1

    def reset(self) -> None:
        """The frame jumps now (e.g. an operator reset): the next tick starts afresh."""
        self.reset_counter += 1
        self._prev = {}

    def update(
        self,
        est: Estimate,
        altitude_m: Mapping[int, float] | None = None,
        epoch: int = 0,
        reported_ne: Mapping[int, tuple[float, float]] | None = None,
    ) -> FramedEstimate | None:
        """The estimate in the swarm frame (None while fewer than two robots are finite).

        altitude_m: robot id -> altitude above the frame's origin (z = -altitude);
        epoch: the engine's epoch (bumped at a reset or method change: the frame jumps);
        reported_ne: robot id -> (north, east) m the vehicle reports of itself."""
        ids = est.robot_ids
        pos = np.asarray(est.position_m, dtype=float).reshape(len(ids), 2)
        ok = np.isfinite(pos).all(axis=1)
        if ok.sum() < 2:
            return None
        if self._epoch is not None and epoch != self._epoch:
            self.reset()
        self._epoch = epoch
        index = {r: k for k, r in enumerate(ids) if ok[k]}
        anchors = [a for a in self.spec.anchors if a.robot_id in index]
        given = {a.robot_id for a in self.spec.anchors}
        for rid, (n, e) in sorted((reported_ne or {}).items()):
            if rid in index and rid not in given and math.isfinite(n) and math.isfinite(e):
                anchors.append(Anchor(rid, float(n), float(e)))
        if len(anchors) >= 2:
            basis, (src, dst) = "anchors", self._anchor_pairs(anchors, pos, index)
            mirror_known = len(anchors) >= 3 and self._spread_2d(dst)
        else:
            uav = anchors[0] if anchors else None
            basis = "uav" if uav is not None else "convention"
            origin_id = uav.robot_id if uav is not None else None
            src, dst = self._convention_pairs(ids, est.uav_ids, pos, index, origin_id)
            if uav is not None:
                dst = dst + np.array([uav.north_m, uav.east_m])
            mirror_known = False
        if self._basis is not None and basis != self._basis:
            self.reset()
        self._basis = basis
        r, t = self._choose(src, dst, pos, ids, index, mirror_known)
        ne = pos @ r.T + t
        self._check_jump(ne, ids, index)
        alt = altitude_m or {}
        down = np.array([-float(alt.get(rid) or 0.0) for rid in ids])
        ned = np.column_stack([ne, down])
        ned[~ok] = np.nan
        self._prev = {rid: ne[k] for rid, k in index.items()}
        return FramedEstimate(
            est.t_ns,
            ids,
            ned,
            est.std_m,
            self.reset_counter,
            basis,
            mirror_known,
            est.uav_ids,
            r,
            t,
        )

    # -- the pieces ---------------------------------------------------------------------
    @staticmethod
    def _spread_2d(pts: np.ndarray) -> bool:
        s = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        return bool(s[0] > 0 and s[1] / s[0] > COLLINEAR_RATIO)

    @staticmethod
    def _anchor_pairs(
        anchors: list[Anchor], pos: np.ndarray, index: dict[int, int]
    ) -> tuple[np.ndarray, np.ndarray]:
        src = np.array([pos[index[a.robot_id]] for a in anchors])
        dst = np.array([(a.north_m, a.east_m) for a in anchors])
        return src, dst

    def _convention_pairs(
        self,
        ids: tuple[int, ...],
        uav_ids: tuple[int, ...],
        pos: np.ndarray,
        index: dict[int, int],
        origin_id: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        uavs = [u for u in uav_ids if u in index]
        origin = origin_id if origin_id is not None else uavs[0] if uavs else min(index)
        toward = self.spec.toward_id
        if toward is None or toward not in index or toward == origin:
            toward = min(r for r in index if r != origin)
        a, b = pos[index[origin]], pos[index[toward]]
        dist = float(np.linalg.norm(b - a))
        return np.array([a, b]), np.array([[0.0, 0.0], [dist, 0.0]])

    def _choose(
        self,
        src: np.ndarray,
        dst: np.ndarray,
        pos: np.ndarray,
        ids: tuple[int, ...],
        index: dict[int, int],
        mirror_known: bool,
    ) -> tuple[np.ndarray, np.ndarray]:
        if mirror_known:
            r, t = _fit(src, dst, None)
            self._det = int(np.sign(np.linalg.det(r)))
            return r, t
        common = [rid for rid in self._prev if rid in index]
        if len(common) < 2:
            return _fit(src, dst, self._det)
        prev = np.array([self._prev[rid] for rid in common])
        cur = pos[[index[rid] for rid in common]]
        best: tuple[float, int, np.ndarray, np.ndarray] | None = None
        for det in (self._det, -self._det):  # the held mirror first: it wins ties
            r, t = _fit(src, dst, det)
            err = float(np.sum((cur @ r.T + t - prev) ** 2))
            if best is None or err < best[0] * 0.5:
                best = (err, det, r, t)
        _, self._det, r, t = best  # type: ignore[misc]
        return r, t

    def _check_jump(self, ne: np.ndarray, ids: tuple[int, ...], index: dict[int, int]) -> None:
        common = [rid for rid in self._prev if rid in index]
        if len(common) < 2:
            return
        prev = np.array([self._prev[rid] for rid in common])
        cur = ne[[index[rid] for rid in common]]
        r, t = _fit(cur, prev, 1)
        shift = float(np.max(np.linalg.norm(cur @ r.T + t - cur, axis=1)))
        if shift > self.spec.max_step_m or _angle(r) > self.spec.max_turn_rad:
            self.reset_counter += 1


def extrapolate(
    prev: FramedEstimate | None, cur: FramedEstimate, t_ns: int, max_ahead_ns: int
) -> np.ndarray:
    """(n, 3) positions of `cur`'s robots at `t_ns`, moved on at the velocity between `prev`
    and `cur` (same reset_counter only), for at most `max_ahead_ns` past `cur`. A move
    within twice the robot's std is noise, not motion: that robot stays put."""
    if prev is None or prev.reset_counter != cur.reset_counter or cur.t_ns <= prev.t_ns:
        return cur.ned_m
    ahead_s = min(max(t_ns - cur.t_ns, 0), max_ahead_ns) / 1e9
    dt_s = (cur.t_ns - prev.t_ns) / 1e9
    index = {r: k for k, r in enumerate(prev.robot_ids)}
    out = cur.ned_m.copy()
    for k, rid in enumerate(cur.robot_ids):
        j = index.get(rid)
        if j is not None:
            step = cur.ned_m[k] - prev.ned_m[j]
            std = float(cur.std_m[k]) if cur.std_m is not None else 0.0
            if math.isfinite(std) and float(np.linalg.norm(step)) <= 2.0 * std:
                continue
            v = step / dt_s
            if np.isfinite(v).all():
                out[k] = cur.ned_m[k] + v * ahead_s
    return out
