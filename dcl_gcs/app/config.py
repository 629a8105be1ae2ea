"""Service configuration: defaults < TOML file < environment (DCL_GCS_*) < command-line flags."""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dcl_gcs.engine import EngineConfig, check_iterations
from dcl_gcs.errors import ConfigError
from dcl_gcs.frame import FrameSpec, parse_anchor
from dcl_gcs.solver import SolverConfig

if TYPE_CHECKING:
    from logs.rotation import RecordingPolicy

ENV_PREFIX = "DCL_GCS_"
DEFAULT_LINK = "udpin:0.0.0.0:14550"
DEFAULT_HTTP_PORT = 8000
DEFAULT_MAVLINK_PORT = 14550
MAX_TICK_HZ = 100.0
LIST_FIELDS = ("links", "allowed_hosts", "allowed_origins", "anchors", "forward")
MAX_DOWNLINK_HZ = 50.0


@dataclass(frozen=True)
class ServiceConfig:
    """Everything `dcl-gcs serve` needs. Field names are the TOML keys and, upper-cased
    with the DCL_GCS_ prefix, the environment variables (lists comma-separated)."""

    links: tuple[str, ...] = (DEFAULT_LINK,)
    host: str = "127.0.0.1"
    port: int = DEFAULT_HTTP_PORT
    tick_hz: float = 10.0
    iterations_per_tick: int = 20
    method: str = "dcl-sparse"
    alpha: float = 0.5
    beta: float = 0.5
    radius_m: float = 0.4
    edge_ttl_s: float = 5.0
    init_span_m: float = 1.0
    seed: int = 0
    record: bool = True
    record_dir: str = "recordings"
    record_max_mb: float = 512.0
    record_max_s: float = 3600.0
    record_budget_mb: float = 10_000.0
    record_when_full: str = "delete-oldest"
    token: str | None = field(default=None, repr=False)
    token_file: str | None = None
    protect_reads: bool = False
    open_reads: bool = False
    allowed_hosts: tuple[str, ...] = ()  # (): the loopback names and the bind address
    allowed_origins: tuple[str, ...] = ()
    max_body_kb: int = 64
    signing_key_file: str | None = None
    signing_key_env: str | None = None
    down_after_s: float = 5.0
    downlink: bool = False
    ws_queue: int = 16
    stats_every_s: float = 1.0
    anchors: tuple[str, ...] = ()  # "ID:NORTH,EAST" (m): robots with known positions
    frame_from_uav: bool = False  # UAVs' own LOCAL_POSITION_NED anchor the frame
    frame_toward: int = 0  # convention without anchors: north towards this robot (0: lowest id)
    downlink_message: str = "vision"  # or "odometry"
    downlink_hz: float = 0.0  # 0: one frame per tick; else up to 50, extrapolated
    heartbeat_type: str = "gcs"  # or "onboard"
    origin: str | None = None  # "LAT,LON[,ALT_M]": SET_GPS_GLOBAL_ORIGIN, map positions
    forward: tuple[str, ...] = ()  # other ground stations that get the vehicles' traffic
    forward_positions: bool = False  # and each estimate as GLOBAL_POSITION_INT (needs origin)
    foxglove_port: int = -1  # the live Foxglove server's port (-1: off; 0: any free one)

    def __post_init__(self) -> None:
        if not 0 < self.tick_hz <= MAX_TICK_HZ:
            raise ConfigError(f"tick rate must be in (0, {MAX_TICK_HZ}] Hz, got {self.tick_hz}")
        check_iterations(self.iterations_per_tick)
        for name in ("down_after_s", "stats_every_s"):
            if not 0 < getattr(self, name) <= 3600:
                raise ConfigError(f"{name} must be in (0, 3600] s, got {getattr(self, name)}")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"HTTP port must be in 0..65535, got {self.port}")
        if not self.links:
            raise ConfigError("at least one MAVLink link is needed")
        if not 1 <= self.ws_queue <= 1024:
            raise ConfigError(f"the WebSocket queue holds 1..1024 messages, got {self.ws_queue}")
        if not 1 <= self.max_body_kb <= 10_240:
            raise ConfigError(f"the request body limit is 1..10240 KB, got {self.max_body_kb}")
        if self.open_reads and self.protect_reads:
            raise ConfigError("open_reads and protect_reads contradict each other: choose one")
        self.engine()  # validates method, gains, radius
        self.recording_policy()
        self.frame_spec()
        self.geo_origin()
        if self.downlink_message not in ("vision", "odometry"):
            raise ConfigError(
                f"downlink_message is vision or odometry, got {self.downlink_message!r}"
            )
        if self.heartbeat_type not in ("gcs", "onboard"):
            raise ConfigError(f"heartbeat_type is gcs or onboard, got {self.heartbeat_type!r}")
        if not 0 <= self.downlink_hz <= MAX_DOWNLINK_HZ:
            raise ConfigError(
                f"downlink_hz must be in 0..{MAX_DOWNLINK_HZ}, got {self.downlink_hz}"
            )
        if not -1 <= self.foxglove_port <= 65535:
            raise ConfigError(
                f"Foxglove port must be in 0..65535 (-1: off), got {self.foxglove_port}"
            )
        if self.forward_positions and self.origin is None:
            raise ConfigError("forward_positions needs an origin (--origin LAT,LON[,ALT])")

    def frame_spec(self) -> FrameSpec:
        return FrameSpec(
            anchors=tuple(parse_anchor(a) for a in self.anchors),
            toward_id=self.frame_toward or None,
        )

    def geo_origin(self) -> tuple[float, float, float] | None:
        """(lat_deg, lon_deg, alt_m) of the frame's origin, None if not configured."""
        if self.origin is None:
            return None
        try:
            parts = [float(v) for v in self.origin.split(",")]
        except ValueError:
            parts = []
        if len(parts) not in (2, 3) or not all(map(math.isfinite, parts)):
            raise ConfigError(
                f"origin is LAT,LON[,ALT_M] in degrees and metres, got {self.origin!r}"
            )
        lat, lon, alt = (*parts, 0.0)[:3]
        if not (-90 < lat < 90 and -180 <= lon <= 180):
            raise ConfigError(f"origin {self.origin!r}: latitude or longitude out of range")
        return lat, lon, alt

    def engine(self) -> EngineConfig:
        return EngineConfig(
            method=self.method,
            solver=SolverConfig(
                alpha=self.alpha, beta=self.beta, iterations=self.iterations_per_tick
            ),
            radius_m=self.radius_m,
            edge_ttl_s=self.edge_ttl_s,
            init_span_m=self.init_span_m,
            seed=self.seed,
        )

    @property
    def reads_need_token(self) -> bool:
        """Reads are guarded when asked, and by default when HTTP listens beyond loopback
        (anyone on the network could read the swarm's positions) unless open_reads says so."""
        from api.security import is_loopback  # here: `--help` loads no web framework

        return self.protect_reads or (not is_loopback(self.host) and not self.open_reads)

    def check_exposure(self, token: str | None) -> None:
        """A service that guards reads needs a token: say so before it starts."""
        if self.reads_need_token and not token:
            why = "--protect-reads" if self.protect_reads else f"HTTP listens on {self.host}"
            raise ConfigError(
                f"{why}: reads need an API token (--token-file or DCL_GCS_TOKEN), "
                "or --open-reads to serve reads to anyone who can reach the port"
            )

    def recording_policy(self) -> RecordingPolicy:
        from logs.rotation import RecordingPolicy  # here: `--help` loads no MCAP library

        if self.record_when_full not in ("delete-oldest", "stop"):
            raise ConfigError(
                f"record_when_full is delete-oldest or stop, got {self.record_when_full!r}"
            )
        return RecordingPolicy(
            max_mb=self.record_max_mb,
            max_s=self.record_max_s,
            budget_mb=self.record_budget_mb,
            when_full="stop" if self.record_when_full == "stop" else "delete-oldest",
        )

    def public(self) -> dict[str, Any]:
        """The configuration without secrets (for the API and the recording's metadata)."""
        d = dataclasses.asdict(self)
        d["token"] = "***" if self.token else None
        for name in LIST_FIELDS:
            d[name] = list(d[name])
        return d


FIELDS = {f.name: f for f in dataclasses.fields(ServiceConfig)}


def _coerce(name: str, value: Any, source: str) -> Any:
    kind = FIELDS[name].type
    try:
        if name in LIST_FIELDS:
            items = value.split(",") if isinstance(value, str) else list(value)
            return tuple(s.strip() for s in items if s.strip())
        if kind in ("bool",) or isinstance(FIELDS[name].default, bool):
            if isinstance(value, bool):
                return value
            text = str(value).strip().lower()
            if text in ("1", "true", "yes", "on"):
                return True
            if text in ("0", "false", "no", "off"):
                return False
            raise ValueError(value)
        default = FIELDS[name].default
        if isinstance(default, int) and not isinstance(default, bool):
            if isinstance(value, float | bool):
                raise ValueError(value)
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        return None if value is None else str(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: {name} has an invalid value {value!r}") from None


def from_toml(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    table = doc.get("service", doc)
    if not isinstance(table, dict):
        raise ConfigError(f"{p}: [service] must be a table")
    unknown = sorted(set(table) - set(FIELDS))
    if unknown:
        raise ConfigError(f"{p}: unknown setting(s) {', '.join(unknown)}")
    return {k: _coerce(k, v, str(p)) for k, v in table.items()}


def from_env(environ: Mapping[str, str]) -> dict[str, Any]:
    out = {}
    for name in FIELDS:
        key = ENV_PREFIX + name.upper()
        if key in environ:
            out[name] = _coerce(name, environ[key], key)
    return out


def load_config(
    toml_path: str | None, environ: Mapping[str, str] | None, flags: Mapping[str, Any]
) -> ServiceConfig:
    """Merge the layers; flags that are None were not given and do not override."""
    values: dict[str, Any] = {}
    if toml_path:
        values.update(from_toml(toml_path))
    values.update(from_env(os.environ if environ is None else environ))
    values.update(
        {k: _coerce(k, v, "--" + k.replace("_", "-")) for k, v in flags.items() if v is not None}
    )
    return ServiceConfig(**values)
