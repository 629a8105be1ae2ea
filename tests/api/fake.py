"""A small fake Backend with fixed views, to test the API without a service."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from api.views import (
    AlePoint,
    ConfigUpdate,
    EdgeView,
    EngineSettings,
    EstimateView,
    GraphView,
    Health,
    LinkShare,
    LinkView,
    MetricsView,
    PlacedRobot,
    Ready,
    RecordingStatus,
    ReplayCommand,
    ReplayStatus,
    RobotEstimate,
    RobotView,
    SessionInfoView,
    SolverSettings,
    TickTiming,
    Traffic,
    VehicleLink,
    WebSocketFigures,
)
from dcl_gcs.errors import ConfigError

TIMING = TickTiming(
    late_ticks=2,
    overrun_ticks=1,
    skipped_ticks=3,
    budget_s=0.1,
    last_s=0.01,
    p50_s=0.01,
    p99_s=0.05,
    max_s=0.2,
)


@dataclass
class FakeBackend:
    """Two robots, one edge; `ready_now` and `calls` let a test steer and observe it."""

    ready_now: bool = True
    recording: RecordingStatus = field(default_factory=lambda: RecordingStatus(active=False))
    settings: EngineSettings = field(
        default_factory=lambda: EngineSettings(
            "dcl-sparse", SolverSettings(0.5, 0.5, 20, "synchronous"), 0.4, 5.0, 1.0, 0
        )
    )
    iterations_per_tick: int = 20
    calls: list[str] = field(default_factory=list)
    replaying: ReplayStatus | None = None  # a served replay's status (None: live)

    def health(self) -> Health:
        return Health("ok", 1.5, 7, self.recording, TIMING, ())

    def ready(self) -> Ready:
        return (
            Ready(True, "1 link(s) open, ticking")
            if self.ready_now
            else Ready(False, "links not open")
        )

    def robots(self) -> list[RobotView]:
        link = VehicleLink(
            mav_type=10,
            packets=5,
            lost=1,
            loss_pct=16.7,
            rejected={"crc": 1},
            links={"udpin:127.0.0.1:14550": LinkShare(5, 1, 16.7)},
        )
        return [
            RobotView(1, "UAV", True, 0.1, link),
            RobotView(2, "UGV", False, None, None, status="ambiguous", std_m=0.2),
        ]

    def links(self) -> list[LinkView]:
        return [
            LinkView(
                name="udpin:127.0.0.1:14550",
                up=True,
                vehicles=2,
                vehicles_up=1,
                reads=9,
                bytes=900,
                packets=40,
                lost=1,
                loss_pct=2.4,
                rate_hz=4.0,
                last_seen_s=0.1,
                noise_bytes=12,
                crc_errors=1,
                unknown_messages=0,
                signing_accepted=0,
                signing_rejected=0,
                rejected={"bad_crc": 1, "nan_range": 2},
                dropped_frames=0,
                dropped_bytes=0,
            )
        ]

    def graph(self) -> GraphView:
        return GraphView(10, 0.4, (EdgeView(1, 2, 0.3, 0.01, 0.2),))

    def estimates(self) -> EstimateView:
        robots = (RobotEstimate(1, 0.0, 0.0, "UAV"), RobotEstimate(2, 0.3, 0.0, "UGV", up=False))
        truth = (PlacedRobot(1, 0.0, 0.0), PlacedRobot(2, 0.3, 0.0))
        return EstimateView(
            10,
            7,
            "dcl-sparse",
            robots,
            140,
            0.001,
            aligned_to_truth=truth,
            truth=truth,
            ale=0.0,
            rmse_m=0.0,
        )

    def metrics(self) -> MetricsView:
        return MetricsView(
            7,
            140,
            0.001,
            0.0,
            0.0,
            2,
            1,
            0,
            Traffic(9, 900, 30, 4, 2, 40, 1),
            {"crc": 1},
            WebSocketFigures(0, 7, 0),
            TIMING,
            self.recording,
        )

    def ale_history(self) -> list[AlePoint]:
        return [AlePoint(5, 1.0), AlePoint(10, 0.5)]

    def session(self) -> SessionInfoView:
        return SessionInfoView(
            self.settings,
            self.iterations_per_tick,
            10.0,
            ("udpin:127.0.0.1:14550",),
            self.recording,
            "0.1.0",
        )

    def configure(self, change: ConfigUpdate) -> SessionInfoView:
        self.calls.append("configure")
        if change.radius_m is not None and change.radius_m > 100:
            raise ConfigError("radius too large for this fake")
        if change.method is not None:
            self.settings = replace(self.settings, method=change.method)
        if change.iterations_per_tick is not None:
            self.iterations_per_tick = change.iterations_per_tick
        return self.session()

    def reset(self) -> SessionInfoView:
        self.calls.append("reset")
        return self.session()

    def start_recording(self) -> RecordingStatus:
        self.recording = RecordingStatus(True, "/tmp/x/rec.mcap", parts=1)
        return self.recording

    def stop_recording(self) -> RecordingStatus:
        self.recording = replace(self.recording, active=False)
        return self.recording

    def replay(self) -> ReplayStatus | None:
        return self.replaying

    def replay_command(self, command: ReplayCommand) -> ReplayStatus:
        if self.replaying is None:
            raise ConfigError("not a replay")
        self.calls.append(f"replay {command.action}")
        playing = {"play": True, "pause": False}.get(command.action, self.replaying.playing)
        self.replaying = replace(
            self.replaying,
            playing=playing,
            speed=command.speed or self.replaying.speed,
            position_s=self.replaying.position_s
            if command.position_s is None
            else command.position_s,
        )
        return self.replaying
