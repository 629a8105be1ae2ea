"""The driver hands each received chunk to the session with the peer it came from."""

from __future__ import annotations

from bridges.ingest import Ingest
from bridges.mavlink import packer
from dcl_gcs.app.driver import dispatch
from dcl_gcs.app.session import Session
from dcl_gcs.engine import Localizer
from dcl_gcs.events import RawFrame


def _ranges(system_id: int, target: int, n: int) -> list[bytes]:
    mav = packer(system_id)
    out = []
    for k in range(n):
        out.append(mav.dcl_range_encode(k, 1.0, 0.01, target, 1).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return out


def test_two_tcp_peers_splitting_frames_each_keep_their_own_tail() -> None:
    """Found by the campaign's tcpin_clients case: without the peer, every client of a
    tcpin link shared one tail again in the live service (15 of 400 frames through)."""
    ingest = Ingest()
    s = Session(Localizer(), ingest)
    link = "tcpin:127.0.0.1:5760"
    for a, b in zip(_ranges(2, 3, 50), _ranges(3, 2, 50), strict=True):
        for peer, part in ((1, a[:7]), (2, b[:13]), (1, a[7:]), (2, b[13:])):
            dispatch(s, RawFrame(0, link, part, peer))
    assert s.counters.ranges == 100
    assert ingest.stats(0).rejected == {}


def test_a_udp_vehicle_is_routed_to_the_address_it_was_heard_from() -> None:
    ingest = Ingest()
    s = Session(Localizer(), ingest)
    dispatch(s, RawFrame(0, "udpin:127.0.0.1:14550", _ranges(4, 5, 1)[0], ("127.0.0.1", 40001)))
    route = ingest.route(4, 0)
    assert route is not None and route.peer == ("127.0.0.1", 40001)
