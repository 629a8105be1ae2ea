"""Scenarios: true positions, sensing radius, range noise and the emitter (UAV).

A `Scenario` fixes everything a trial needs; its `seed` drives every random draw
(formation, noise, initial estimates) through independent child streams, so the same
scenario always gives the same trial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dcl_gcs.error_models import ErrorModel
from dcl_gcs.errors import ConfigError

FORMATIONS = ("lattice", "random")
EMITTER_CHOICES = ("none", "boundary", "centre")


@dataclass(frozen=True)
class Scenario:
    """One localization problem instance.

    truth_m: (n, 2) true positions, emitter included when it is a node of the swarm.
    emitter: index of the UAV node in `truth_m`, or None.
    errors: the range error model; None is Gaussian with noise_std_m (the paper's).
    """

    truth_m: np.ndarray
    radius_m: float
    noise_std_m: float = 0.0
    emitter: int | None = None
    seed: int = 0
    formation: str = "lattice"
    side_m: float = 1.0
    meta: dict[str, object] = field(default_factory=dict, compare=False)
    errors: ErrorModel | None = field(default=None, compare=False)

    @property
    def n_nodes(self) -> int:
        return int(self.truth_m.shape[0])

    def rng(self, stream: str) -> np.random.Generator:
        """An independent generator for one use ("noise", "init", ...) of this seed."""
        key = int.from_bytes(stream.encode()[:8].ljust(8, b"\0"), "little")
        return np.random.default_rng([self.seed, key])

    def describe(self) -> dict[str, object]:
        """A JSON-ready summary (no arrays)."""
        return {
            "formation": self.formation,
            "robots": self.n_nodes,
            "side_m": self.side_m,
            "radius_m": self.radius_m,
            "noise_std_m": self.noise_std_m,
            "emitter": self.emitter,
            "ggr_threshold_m": ggr_threshold(self.n_nodes, self.side_m),
            **({"errors": self.errors.name} if self.errors is not None else {}),
            **self.meta,
        }


def ggr_threshold(n_robots: int, side_m: float = 1.0) -> float:
    """The paper's GGR radius `2*sqrt(2)*sqrt(log10(n)/n)`, scaled to the side.

    The paper writes log without a base; log10 is what reproduces its 0.669 for n = 25.
    """
    if n_robots < 2:
        raise ConfigError(f"GGR threshold needs at least 2 robots, got {n_robots}")
    return side_m * 2.0 * math.sqrt(2.0) * math.sqrt(math.log10(n_robots) / n_robots)


def lattice_positions(n_robots: int, side_m: float) -> np.ndarray:
    """(n, 2) square lattice filling [0, side]^2; n must be a perfect square."""
    k = math.isqrt(n_robots)
    if k * k != n_robots or k < 2:
        raise ConfigError(f"a lattice needs a square robot count >= 4, got {n_robots}")
    ticks = np.linspace(0.0, side_m, k)
    gx, gy = np.meshgrid(ticks, ticks, indexing="xy")
    return np.column_stack([gx.ravel(), gy.ravel()])


def random_positions(n_robots: int, side_m: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) uniform in [0, side]^2."""
    if n_robots < 3:
        raise ConfigError(f"need at least 3 robots, got {n_robots}")
    return rng.uniform(0.0, side_m, size=(n_robots, 2))


def load_formation_csv(path: str | Path) -> np.ndarray:
    """(n, 2) positions from a CSV of `x,y` rows (an optional header row is skipped)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"formation file not found: {p}")
    try:
        text = p.read_text()
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        if lines and not _is_number(lines[0].split(",")[0]):
            lines = lines[1:]
        rows = [[float(v) for v in ln.split(",")[:2]] for ln in lines]
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: not a CSV of x,y numbers ({exc})") from None
    short = next((k for k, r in enumerate(rows) if len(r) != 2), None)
    if short is not None:
        raise ConfigError(f"{p}: row {short + 1} has {len(rows[short])} value(s); each row is x,y")
    pos = np.asarray(rows, dtype=float) if rows else np.empty((0, 2))
    if pos.shape[0] < 3:
        raise ConfigError(f"{p}: need at least 3 positions, found {pos.shape[0]}")
    if not np.isfinite(pos).all():
        raise ConfigError(f"{p}: positions must be finite numbers")
    return pos


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def boundary_node(truth_m: np.ndarray) -> int:
    """The node farthest from the centroid (a corner of a lattice); lowest index on ties.

    The paper puts the UAV "at one of the boundary nodes" without saying which; its
    placement experiment finds ALE falls as the UAV moves out, so we take the farthest.
    """
    dist = np.linalg.norm(truth_m - truth_m.mean(axis=0), axis=1)
    return int(np.flatnonzero(dist >= dist.max() - 1e-12)[0])


def centre_node(truth_m: np.ndarray) -> int:
    """The node nearest the centroid; lowest index on ties."""
    dist = np.linalg.norm(truth_m - truth_m.mean(axis=0), axis=1)
    return int(np.flatnonzero(dist <= dist.min() + 1e-12)[0])


def make_scenario(
    formation: str = "lattice",
    n_robots: int = 25,
    side_m: float = 1.0,
    radius_m: float = 0.4,
    noise_std_m: float = 0.0,
    emitter: str | int | tuple[float, float] | None = "boundary",
    seed: int = 0,
    errors: ErrorModel | None = None,
) -> Scenario:
    """Build a scenario.

    formation: "lattice", "random" or a path to a CSV of x,y rows (then n_robots is ignored).
    emitter: "none"/None, "boundary" (the paper's choice), "centre", a node index, or an
        (x, y) position for an extra UAV node appended after the robots.
    """
    if not (side_m > 0 and math.isfinite(side_m)):
        raise ConfigError(f"side must be a positive number of metres, got {side_m}")
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ConfigError(f"sensing radius must be positive, got {radius_m}")
    if not (noise_std_m >= 0 and math.isfinite(noise_std_m)):
        raise ConfigError(f"range noise std must be >= 0, got {noise_std_m}")
    probe = Scenario(np.empty((0, 2)), radius_m, seed=seed)
    if formation == "lattice":
        truth = lattice_positions(n_robots, side_m)
    elif formation == "random":
        truth = random_positions(n_robots, side_m, probe.rng("formation"))
    else:
        truth = load_formation_csv(formation)
        side_m = float(np.ptp(truth, axis=0).max()) or side_m
    idx: int | None
    if emitter is None or emitter == "none":
        idx = None
    elif emitter == "boundary":
        idx = boundary_node(truth)
    elif emitter in ("centre", "center"):
        idx = centre_node(truth)
    elif isinstance(emitter, tuple | list):
        if len(emitter) != 2:
            raise ConfigError(f"an emitter position is (x, y), got {emitter!r}")
        truth = np.vstack([truth, np.asarray(emitter, dtype=float)])
        idx = truth.shape[0] - 1
    elif isinstance(emitter, int | np.integer):
        if not 0 <= int(emitter) < truth.shape[0]:
            raise ConfigError(f"emitter index {emitter} outside 0..{truth.shape[0] - 1}")
        idx = int(emitter)
    else:
        raise ConfigError(
            f"emitter must be none, boundary, centre, an index or x,y; got {emitter!r}"
        )
    return Scenario(
        truth_m=truth,
        radius_m=float(radius_m),
        noise_std_m=float(noise_std_m),
        emitter=idx,
        seed=int(seed),
        formation=formation if formation in FORMATIONS else str(formation),
        side_m=float(side_m),
        errors=errors,
    )


def parse_emitter(text: str) -> str | int | tuple[float, float]:
    """Parse a CLI emitter spec: none|boundary|centre|INDEX|X,Y."""
    t = text.strip().lower()
    if t in ("none", "boundary", "centre", "center"):
        return t
    if "," in t:
        try:
            x, y = (float(v) for v in t.split(","))
        except ValueError:
            raise ConfigError(f"emitter position must be X,Y, got {text!r}") from None
        return (x, y)
    try:
        return int(t)
    except ValueError:
        raise ConfigError(
            f"emitter must be none, boundary, centre, an index or X,Y; got {text!r}"
        ) from None
