"""The autopilot stream's pieces that need no link: fixes from a framed estimate, its rate."""

from __future__ import annotations

import asyncio
from typing import Any

import numpy as np
import pytest

from bridges.autopilot import Fix
from bridges.autopilot_stream import MAX_RATE_HZ, AutopilotStream, fixes_of
from dcl_gcs.errors import ConfigError
from dcl_gcs.frame import FramedEstimate


def test_each_robot_gets_its_own_fix_with_its_std_and_the_frame_counter() -> None:
    ned = np.array([[1.0, 2.0, -0.5], [3.0, 4.0, 0.0]])
    framed = FramedEstimate(0, (7, 9), ned, np.array([0.1, np.inf]), 3, "anchors", True)
    fixes = fixes_of(framed, ned)
    assert fixes[7] == Fix(1.0, 2.0, -0.5, 0.1, 3)
    assert fixes[9].std_m == float("inf") and fixes[9].reset_counter == 3
    no_std = FramedEstimate(0, (7,), ned[:1], None, 0, "convention", False)
    assert fixes_of(no_std, ned[:1])[7].std_m is None


def test_a_rate_beyond_what_autopilots_fuse_is_refused() -> None:
    loop = asyncio.new_event_loop()
    try:
        parts: Any = None  # the check comes before any part is used
        with pytest.raises(ConfigError, match="downlink rate"):
            AutopilotStream(parts, parts, lambda frames: None, loop, rate_hz=MAX_RATE_HZ + 1)
    finally:
        loop.close()
