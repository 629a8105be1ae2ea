"""The service's recording: start, stop and status of the session's MCAP file.

The recorder is swapped on the engine thread (`EngineThread.call`), so no event is
written half to one file and half to none.
"""

from __future__ import annotations

import json
import logging
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from api.views import RecordingStatus
from dcl_gcs.app.engine_thread import EngineThread
from dcl_gcs.app.session import Session
from logs.recorder import Recorder, session_path

log = logging.getLogger(__name__)


def status_of(rec: Recorder | None, active: bool) -> RecordingStatus:
    if rec is None:
        return RecordingStatus(active=False)
    h = rec.health
    return RecordingStatus(
        active=active, path=str(h.path), ok=h.ok, error=h.error, messages=h.messages
    )


class Recording:
    """Records `session` to files in `directory`; `service_config`: the settings stored in
    each file's metadata (no secrets)."""

    def __init__(
        self,
        session: Session,
        ticker: EngineThread,
        directory: str | Path,
        service_config: dict[str, Any],
    ) -> None:
        self.session = session
        self.ticker = ticker
        self.directory = Path(directory)
        self.service_config = service_config
        self.recorder: Recorder | None = None
        self.last: Recorder | None = None

    def start(self) -> RecordingStatus:
        """Start a new file (no-op when one is open); the status."""
        return self.ticker.call(self._start).result()

    def stop(self, timeout_s: float | None = None) -> RecordingStatus:
        """Finish the current file (no-op when none is open); the status of the last file.
        If the engine thread does not get to it within timeout_s, finish it from here."""
        try:
            return self.ticker.call(self._stop).result(timeout_s)
        except TimeoutError:
            log.warning("engine busy: finishing the recording without it")
            return self._stop()

    def status(self) -> RecordingStatus:
        rec = self.recorder
        return status_of(rec, True) if rec is not None else status_of(None, False)

    def _start(self) -> RecordingStatus:
        if self.recorder is None:
            path = session_path(self.directory, datetime.now(UTC))
            meta = {
                **self.session.metadata(),
                "service": {k: json.dumps(v) for k, v in self.service_config.items()},
            }
            rec = Recorder(path, meta)
            ctl = self.session.start_control(time.time_ns())
            rec.control(ctl.t_ns, ctl.action, ctl.config)
            self.recorder = self.session.recorder = rec
            log.info("recording to %s", path)
        return self.status()

    def _stop(self) -> RecordingStatus:
        rec, self.recorder = self.recorder, None
        self.session.recorder = None
        if rec is not None:
            rec.close()
            self.last = rec
        return status_of(self.last, False)
