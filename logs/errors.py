"""Errors of the logs room.

LogError(DclError)   an MCAP file is missing, empty, not MCAP, or unreadable; one clear line.
"""

from __future__ import annotations

from dcl_gcs.errors import DclError


class LogError(DclError):
    """A session log cannot be read (missing, empty, not MCAP, damaged beyond salvage)."""
