"""Motion of the emulated formation: still, translating, rotating, or a random walk."""

from __future__ import annotations

import math

import numpy as np

from dcl_gcs.errors import ConfigError

MOTIONS = ("none", "translate", "rotate", "walk")


class Motion:
    """Positions of the formation over time. truth0_m: (n, 2) positions at t = 0.

    translate: the whole formation moves along +x at speed_m_s. rotate: about its centroid,
    the outermost robot moving at speed_m_s. walk: every robot steps speed_m_s / rate_hz
    per tick in a random direction, kept inside the formation's bounding box.
    """

    def __init__(
        self,
        kind: str,
        truth0_m: np.ndarray,
        speed_m_s: float,
        rng: np.random.Generator,
    ) -> None:
        if kind not in MOTIONS:
            raise ConfigError(f"motion must be one of {', '.join(MOTIONS)}; got {kind!r}")
        if not (speed_m_s >= 0 and math.isfinite(speed_m_s)):
            raise ConfigError(f"speed must be >= 0 m/s, got {speed_m_s}")
        self.kind = kind
        self.speed_m_s = float(speed_m_s)
        self._truth0 = np.asarray(truth0_m, dtype=float).copy()
        self._pos = self._truth0.copy()
        self._rng = rng
        self._lo = self._truth0.min(axis=0)
        self._hi = self._truth0.max(axis=0)
        self._centre = self._truth0.mean(axis=0)
        reach = float(np.linalg.norm(self._truth0 - self._centre, axis=1).max())
        self._omega = self.speed_m_s / reach if reach > 0 else 0.0
        self._last_t = 0.0

    def at(self, t_s: float) -> np.ndarray:
        """(n, 2) positions at time t_s (s since start); for a walk, t_s must not decrease."""
        if self.kind == "none" or self.speed_m_s == 0.0:
            return self._truth0
        if self.kind == "translate":
            return self._truth0 + np.array([self.speed_m_s * t_s, 0.0])
        if self.kind == "rotate":
            a = self._omega * t_s
            c, s = math.cos(a), math.sin(a)
            rel = self._truth0 - self._centre
            return self._centre + rel @ np.array([[c, s], [-s, c]])
        dt = t_s - self._last_t
        if dt > 0:
            heading = self._rng.uniform(0.0, 2 * math.pi, size=self._pos.shape[0])
            step = self.speed_m_s * dt
            self._pos = self._pos + step * np.column_stack([np.cos(heading), np.sin(heading)])
            self._pos = np.clip(self._pos, self._lo, self._hi)
            self._last_t = t_s
        return self._pos
