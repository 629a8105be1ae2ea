"""The campaign's one error: a case could not measure what it checks.

DclError
└── CampaignFailure   a case cannot go on (no recorder, no estimate, no ingest to read):
                      its row fails with this reason instead of a traceback
"""

from __future__ import annotations

from typing import TypeVar

from dcl_gcs.errors import DclError

T = TypeVar("T")


class CampaignFailure(DclError):
    """A case could not measure what it checks; the message says what was missing."""


def need(value: T | None, missing: str) -> T:
    """value, or CampaignFailure(missing) when it is None."""
    if value is None:
        raise CampaignFailure(missing)
    return value
