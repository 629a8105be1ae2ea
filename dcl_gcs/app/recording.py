"""The service's recording: start, stop and status of the session's MCAP files, rotated
by size and time under a disk budget (`logs.rotation`).

The recorder is swapped on the engine thread (`EngineThread.call`), so no event is
written half to one file and half to none.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from api.views import RecordingStatus
from dcl_gcs.app.engine_thread import EngineThread
from dcl_gcs.app.session import Session
from dcl_gcs.frame import FrameSpec, SwarmFrame
from logs.rotation import RecordingPolicy, RotatingRecorder
from logs.rotation import RecordingStatus as PartsStatus

log = logging.getLogger(__name__)


def status_view(s: PartsStatus | None) -> RecordingStatus:
    """The recording's status as the API shows it (inactive before the first start)."""
    if s is None:
        return RecordingStatus(active=False)
    return RecordingStatus(
        active=s.active,
        path=None if s.path is None else str(s.path),
        ok=s.ok,
        error=s.error,
        messages=s.messages,
        bytes=s.bytes,
        parts=s.parts,
        dir_bytes=s.dir_bytes,
        budget_bytes=s.budget_bytes,
    )


class Recording:
    """Records `session` to parts in `directory` under `policy`; `service_config`: the
    settings stored in each file's metadata (no secrets)."""

    def __init__(
        self,
        session: Session,
        ticker: EngineThread,
        directory: str | Path,
        service_config: dict[str, Any],
        policy: RecordingPolicy | None = None,
        frame_spec: FrameSpec | None = None,
    ) -> None:
        self.frame_spec = frame_spec  # given: /tf places the swarm in its anchored frame
        self.session = session
        self.ticker = ticker
        self.directory = Path(directory)
        self.service_config = service_config
        self.policy = policy or RecordingPolicy()
        self.recorder: RotatingRecorder | None = None
        self.last: RotatingRecorder | None = None

    def start(self) -> RecordingStatus:
        """Start a new recording (no-op when one is open); the status."""
        return self.ticker.call(self._start).result()

    def stop(self, timeout_s: float | None = None) -> RecordingStatus:
        """Finish the current recording (no-op when none is open); the last one's status.
        If the engine thread does not get to it within timeout_s, finish it from here."""
        try:
            return self.ticker.call(self._stop).result(timeout_s)
        except TimeoutError:
            log.warning("engine busy: finishing the recording without it")
            return self._stop()

    def status(self) -> RecordingStatus:
        rec = self.recorder or self.last
        return status_view(None if rec is None else rec.status)

    def _start(self) -> RecordingStatus:
        if self.recorder is None:
            meta = {**self.session.metadata(), "service": self.service_config}
            frame = SwarmFrame(self.frame_spec) if self.frame_spec is not None else None
            rec = RotatingRecorder(self.directory, meta, self.policy, frame=frame)
            ctl = self.session.start_control(time.time_ns())
            rec.control(ctl.t_ns, ctl.action, ctl.config)
            self.recorder = self.session.recorder = rec
            log.info("recording to %s", rec.path)
        return self.status()

    def _stop(self) -> RecordingStatus:
        rec, self.recorder = self.recorder, None
        self.session.recorder = None
        if rec is not None:
            rec.close()
            self.last = rec
        return self.status()
