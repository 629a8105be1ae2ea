"""The one place that imports the generated dialect (pymavlink's MAVLink 2 code).

MAVLINK20=1 is set before anything of pymavlink loads, so that any later `mavutil`
import agrees with the v2 dialect (FACTS: otherwise signing is silently lost).
"""

from __future__ import annotations

import os
from types import ModuleType

os.environ.setdefault("MAVLINK20", "1")

from bridges.dialect.generated import dcl as _dcl

GCS_SYSTEM_ID = 255
TRUTH_SYSTEM_ID = 250
MAX_VEHICLE_ID = 249


def dialect() -> ModuleType:
    """The generated pymavlink module of dcl.xml (common.xml included)."""
    return _dcl


def packer(
    system_id: int,
    component_id: int = 1,
    signing_key: bytes | None = None,
    link_id: int = 0,
    timestamp: int = 0,
) -> _dcl.MAVLink:
    """A pymavlink MAVLink object that packs frames for one system (optionally signing them).

    timestamp: initial signing timestamp, 10 us units since 2015-01-01 UTC.
    """
    mav = _dcl.MAVLink(None, system_id, component_id)
    if signing_key is not None:
        mav.signing.secret_key = signing_key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = timestamp
    return mav
