"""The API's view of the running service (implements `api.backend.Backend`)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from dcl_gcs import __version__
from dcl_gcs.app.session import check_iterations
from dcl_gcs.engine import engine_config_to_dict
from dcl_gcs.events import Control

CONTROL_TIMEOUT_S = 5.0

if TYPE_CHECKING:
    from dcl_gcs.app.service import Service
    from dcl_gcs.app.session import Session


def _recording(service: Service) -> dict[str, Any]:
    return service.recording.status()


class ServiceBackend:
    def __init__(self, service: Service) -> None:
        self.s = service

    @property
    def _session(self) -> Session:
        return self.s.session

    def health(self) -> dict[str, Any]:
        rec = _recording(self.s)
        problems = []
        if rec["active"] and not rec["ok"]:
            problems.append(f"recording failed: {rec['error']}")
        if self._session.engine.divergences:
            problems.append(
                f"engine restarted {self._session.engine.divergences} time(s) after divergence"
            )
        return {
            "status": "degraded" if problems else "ok",
            "uptime_s": (time.time_ns() - self.s.started_ns) / 1e9,
            "ticks": self._session.counters.ticks,
            "recording": rec,
            "problems": problems,
        }

    def ready(self) -> tuple[bool, str]:
        if not self.s.links.open_count:
            return False, "links not open"
        if self._session.counters.ticks == 0:
            return False, "engine has not ticked yet"
        return True, f"{self.s.links.open_count} link(s) open, ticking"

    def robots(self) -> list[dict[str, Any]]:
        now = time.time_ns()
        seen = {v["system_id"]: v for v in self._session.vehicles(now)}
        uav = set(self._session.engine.uav_ids)
        out = []
        for rid in sorted(set(self._session.engine.robot_ids) | set(seen)):
            v = seen.get(rid, {})
            out.append(
                {
                    "id": rid,
                    "kind": "UAV" if rid in uav or v.get("is_uav") else "UGV",
                    "up": bool(v.get("up", False)),
                    "last_seen_s": v.get("last_seen_s"),
                    "link": {
                        k: v[k] for k in v if k not in ("system_id", "is_uav", "up", "last_seen_s")
                    },
                }
            )
        return out

    def graph(self) -> dict[str, Any]:
        now = time.time_ns()
        eng = self._session.engine
        return {
            "t_ns": now,
            "radius_m": eng.config.radius_m,
            "edges": [
                {
                    "a": e.a,
                    "b": e.b,
                    "range_m": e.range_m,
                    "std_m": e.std_m,
                    "age_s": max(e.age_s, 0.0),
                }
                for e in eng.edges(now)
            ],
        }

    def estimates(self) -> dict[str, Any]:
        sess = self._session
        est = sess.latest or sess.engine.estimate(time.time_ns())
        uav = set(est.uav_ids)

        def kind(r: int) -> str:
            return "UAV" if r in uav else "UGV"

        robots = [
            {
                "id": r,
                "x_m": float(est.position_m[k, 0]),
                "y_m": float(est.position_m[k, 1]),
                "kind": kind(r),
            }
            for k, r in enumerate(est.robot_ids)
        ]
        score = sess.latest_score
        aligned = (
            None
            if score is None
            else [
                {"id": r, "x_m": x, "y_m": y, "kind": kind(r)}
                for r, (x, y) in score.aligned_m.items()
            ]
        )
        return {
            "t_ns": est.t_ns,
            "tick": est.tick,
            "method": est.method,
            "frame": "swarm",
            "robots": robots,
            "aligned_to_truth": aligned,
        }

    def metrics(self) -> dict[str, Any]:
        sess = self._session
        c = sess.counters
        eng = sess.engine
        stats = sess.stats(time.time_ns())
        rejected = dict(stats.get("rejected", {}))
        for k, v in c.rejected.items():
            rejected[f"engine_{k}"] = v
        hub = self.s.hub
        score = sess.latest_score
        return {
            "ticks": c.ticks,
            "iterations": eng.iterations,
            "residual_m": eng.residual_m,
            "ale": None if score is None else score.ale,
            "rmse_m": None if score is None else score.rmse_m,
            "robots": len(eng.robot_ids),
            "edges": len(eng.edges(0)),
            "divergences": eng.divergences,
            "counters": {
                "reads": c.frames,
                "bytes": c.bytes,
                "ranges": c.ranges,
                "vehicle_heartbeats": c.vehicles_seen,
                "truth_samples": c.truth_samples,
                "packets": int(stats.get("packets", 0)),
                "lost": int(stats.get("lost", 0)),
                "late_ticks": self.s.ticker.late_ticks,
                "skipped_ticks": self.s.ticker.skipped_ticks,
                "overrun_ticks": self.s.ticker.overrun_ticks,
                "cut_ticks": c.cut_ticks,
            },
            "rejected": rejected,
            "websocket": {
                "clients": len(hub.subscribers),
                "published": hub.published,
                "dropped": sum(s.dropped for s in hub.subscribers),
            },
        }

    def ale_history(self) -> list[dict[str, Any]]:
        return [{"t_ns": t, "ale": a} for t, a in self._session.ale_history]

    def session(self) -> dict[str, Any]:
        sess = self._session
        return {
            "engine": sess.control_config(sess.engine.config),
            "iterations_per_tick": sess.iterations_per_tick,
            "tick_hz": self.s.config.tick_hz,
            "links": list(self.s.config.links),
            "recording": _recording(self.s),
            "version": __version__,
        }

    def prometheus(self) -> str:
        m = self.metrics()
        lines = []

        def g(name: str, value: Any, help_: str, kind: str = "gauge", labels: str = "") -> None:
            if value is None:
                return
            lines.append(f"# HELP dcl_gcs_{name} {help_}")
            lines.append(f"# TYPE dcl_gcs_{name} {kind}")
            lines.append(f"dcl_gcs_{name}{labels} {float(value)}")

        g("ticks_total", m["ticks"], "engine ticks", "counter")
        g("iterations_total", m["iterations"], "solver iterations", "counter")
        g("residual_m", m["residual_m"], "RMS range residual of the last tick")
        g("ale", m["ale"], "ALE against the source's truth")
        g("rmse_m", m["rmse_m"], "aligned RMSE against the source's truth")
        g("robots", m["robots"], "robots known to the engine")
        g("edges", m["edges"], "edges held by the engine")
        g("divergences_total", m["divergences"], "engine restarts after divergence", "counter")
        for k, v in m["counters"].items():
            g(f"{k}_total", v, f"{k.replace('_', ' ')}", "counter")
        lines.append("# HELP dcl_gcs_rejected_total inputs rejected, by kind")
        lines.append("# TYPE dcl_gcs_rejected_total counter")
        for k, v in sorted(m["rejected"].items()):
            lines.append(f'dcl_gcs_rejected_total{{kind="{k}"}} {float(v)}')
        g("websocket_clients", m["websocket"]["clients"], "connected WebSocket clients")
        g(
            "websocket_dropped_total",
            m["websocket"]["dropped"],
            "messages dropped for slow clients",
            "counter",
        )
        return "\n".join(lines) + "\n"

    def configure(self, changes: dict[str, Any]) -> dict[str, Any]:
        sess = self._session
        new = sess.engine.config.changed(changes)
        ipt = changes.get("iterations_per_tick")
        if ipt is not None:
            check_iterations(ipt)
        config = {**engine_config_to_dict(new)}
        if ipt is not None:
            config["iterations_per_tick"] = ipt
        ev = Control(time.time_ns(), "reconfigure", config)
        self.s.ticker.call(lambda: sess.control(ev)).result(CONTROL_TIMEOUT_S)
        return self.session()

    def reset(self) -> None:
        ev = Control(time.time_ns(), "reset", {})
        self.s.ticker.call(lambda: self._session.control(ev)).result(CONTROL_TIMEOUT_S)

    def start_recording(self) -> dict[str, Any]:
        return self.s.recording.start()

    def stop_recording(self) -> dict[str, Any]:
        return self.s.recording.stop()
