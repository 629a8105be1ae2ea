"""The Prometheus text exposition of `GET /metrics`, from the metrics and health views.

Names follow Prometheus' rules, as `promtool check metrics` checks them: base units spelled
out (`_meters`, `_seconds`, `_bytes`), counters end in `_total`, one HELP and one TYPE per
family, no family twice.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from api.views import Health, LinkView, MetricsView, RecordingStatus, TickTiming

PREFIX = "dcl_gcs_"
CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"
Sample = tuple[str, float | int]  # (label text, e.g. 'kind="crc"' or '', value)

# Traffic field -> (family name, help)
TRAFFIC = {
    "reads": ("reads_total", "datagrams or stream chunks read from the links"),
    "bytes": ("received_bytes_total", "bytes read from the links"),
    "ranges": ("ranges_total", "range reports that reached the engine"),
    "vehicle_heartbeats": ("vehicle_heartbeats_total", "vehicle HEARTBEATs decoded"),
    "truth_samples": ("truth_samples_total", "ground-truth samples from the source"),
    "packets": ("packets_total", "MAVLink packets decoded"),
    "lost": ("lost_packets_total", "MAVLink packets lost (sequence gaps)"),
}


def _value(v: float | int) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, int):
        return str(v)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "+Inf" if v > 0 else "-Inf"
    return repr(float(v))


def _label(value: str) -> str:
    return value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


class _Exposition:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.families: set[str] = set()

    def family(self, name: str, kind: str, help_: str, samples: Iterable[Sample]) -> None:
        full = PREFIX + name
        if full in self.families:
            raise ValueError(f"metric family {full} written twice")
        self.families.add(full)
        self.lines.append(f"# HELP {full} {help_}")
        self.lines.append(f"# TYPE {full} {kind}")
        for labels, v in samples:
            self.lines.append(
                f"{full}{{{labels}}} {_value(v)}" if labels else f"{full} {_value(v)}"
            )

    def one(self, name: str, kind: str, help_: str, value: float | int | None) -> None:
        if value is not None:
            self.family(name, kind, help_, [("", value)])


def _ticking(out: _Exposition, t: TickTiming) -> None:
    out.one("late_ticks_total", "counter", "ticks started after their deadline", t.late_ticks)
    out.one("overrun_ticks_total", "counter", "ticks cut short by their budget", t.overrun_ticks)
    out.one(
        "skipped_ticks_total", "counter", "ticks not run (the engine was busy)", t.skipped_ticks
    )
    out.one("tick_budget_seconds", "gauge", "time budget of one tick (1/tick_hz)", t.budget_s)
    quantiles = [
        (q, v) for q, v in (("0.5", t.p50_s), ("0.99", t.p99_s), ("1", t.max_s)) if v is not None
    ]
    out.family(
        "tick_duration_seconds",
        "summary",
        "duration of the recent ticks",
        [(f'quantile="{q}"', v) for q, v in quantiles],
    )


def _recording(out: _Exposition, r: RecordingStatus) -> None:
    out.one("recording_active", "gauge", "1 while a recording is open", int(r.active))
    out.one("recording_ok", "gauge", "0 when the recording failed or was stopped", int(r.ok))
    out.one("recording_messages", "gauge", "messages in the current recording", r.messages)
    out.one("recording_bytes", "gauge", "bytes of the current recording file", r.bytes)
    out.one("recording_parts", "gauge", "files of the current recording (rotation)", r.parts)
    out.one("recording_dir_bytes", "gauge", "bytes in the recording directory", r.dir_bytes)
    out.one("recording_budget_bytes", "gauge", "disk budget of the directory", r.budget_bytes)


# LinkView field -> (family name, type, help); each sample labelled with its link
LINK = {
    "up": ("link_up", "gauge", "1 while the link was heard from within down_after_s"),
    "reads": ("link_reads_total", "counter", "datagrams or stream chunks read, per link"),
    "bytes": ("link_received_bytes_total", "counter", "bytes read, per link"),
    "packets": ("link_packets_total", "counter", "MAVLink packets decoded, per link"),
    "lost": ("link_lost_packets_total", "counter", "MAVLink packets lost, per link"),
    "crc_errors": ("link_crc_errors_total", "counter", "frames with a bad CRC, per link"),
    "noise_bytes": ("link_noise_bytes_total", "counter", "bytes outside any frame, per link"),
}


def _links(out: _Exposition, links: Iterable[LinkView]) -> None:
    links = list(links)
    if not links:
        return
    for field_name, (name, kind, help_) in LINK.items():
        out.family(
            name,
            kind,
            help_,
            [(f'link="{_label(k.name)}"', getattr(k, field_name)) for k in links],
        )
    out.family(
        "link_rejected_total",
        "counter",
        "frames rejected, per link and kind",
        [
            (f'link="{_label(k.name)}",kind="{_label(kind)}"', n)
            for k in links
            for kind, n in sorted(k.rejected.items())
        ],
    )


def render(m: MetricsView, health: Health, links: Iterable[LinkView] = ()) -> str:
    """The exposition text (ends with a newline); links: per-link families when given."""
    out = _Exposition()
    out.one("uptime_seconds", "gauge", "seconds since the service started", health.uptime_s)
    out.one("health_degraded", "gauge", "1 when health is degraded", int(health.status != "ok"))
    out.one("ticks_total", "counter", "engine ticks", m.ticks)
    out.one("iterations_total", "counter", "solver iterations", m.iterations)
    out.one("residual_meters", "gauge", "RMS range residual of the last tick", m.residual_m)
    out.one("ale_meters", "gauge", "ALE (sum over ordered pairs) against the truth", m.ale)
    out.one("rmse_meters", "gauge", "aligned RMSE against the source's truth", m.rmse_m)
    out.one("robots", "gauge", "robots known to the engine", m.robots)
    out.one("edges", "gauge", "edges held by the engine", m.edges)
    out.one("divergences_total", "counter", "engine restarts after divergence", m.divergences)
    for field_name, (name, help_) in TRAFFIC.items():
        out.one(name, "counter", help_, getattr(m.counters, field_name))
    out.family(
        "rejected_total",
        "counter",
        "inputs rejected, by kind",
        [(f'kind="{_label(k)}"', v) for k, v in sorted(m.rejected.items())],
    )
    _ticking(out, m.ticking)
    ws = m.websocket
    out.one("websocket_clients", "gauge", "connected WebSocket clients", ws.clients)
    out.one("websocket_published_total", "counter", "tick messages published", ws.published)
    out.one("websocket_dropped_total", "counter", "messages dropped for slow clients", ws.dropped)
    _recording(out, m.recording)
    _links(out, links)
    return "\n".join(out.lines) + "\n"
