"""The fast scanner agrees with pymavlink's own parser, and resynchronises after junk."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20.common import x25crc

from bridges.codec import ScanCounts, scan, x25_crc
from bridges.mavlink import dialect, packer


def _frames(n: int, seed: int = 0) -> list[bytes]:
    rng = np.random.default_rng(seed)
    mav = packer(7)
    out = []
    for k in range(n):
        msg = mav.dcl_range_encode(k, float(rng.uniform(0, 5)), 0.1, 9, 1)
        out.append(msg.pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return out


def test_crc_matches_pymavlink():
    rng = np.random.default_rng(1)
    for _ in range(200):
        b = rng.bytes(int(rng.integers(0, 300)))
        assert x25_crc(b) == x25crc(b).crc


def test_scan_finds_what_pymavlink_finds_in_valid_traffic():
    d = dialect()
    mav = packer(3)
    msgs = [
        mav.heartbeat_encode(10, 0, 0, 0, 4, 3),
        mav.altitude_encode(1, 2.0, 3.0, 2.0, 2.0, 0.0, 0.0),
        mav.dcl_range_encode(5, 1.25, 0.05, 4, 1),
    ]
    data = b"".join(m.pack(mav) for m in msgs)
    frames, used = scan(data, ScanCounts())
    ref = d.MAVLink(None, 255, 0)
    ref.robust_parsing = True
    parsed = ref.parse_buffer(data)
    assert used == len(data)
    assert [f.msg_id for f in frames] == [m.get_msgId() for m in parsed]
    assert [f.raw for f in frames] == [bytes(m.get_msgbuf()) for m in parsed]


def test_a_stray_header_does_not_swallow_the_frames_behind_it():
    good = _frames(3)
    fake = bytes([0xFD, 200, 0, 0, 0, 1, 1, 0, 0, 0])  # claims a 200-byte payload
    counts = ScanCounts()
    frames, _ = scan(fake + b"".join(good), counts)
    assert [f.raw for f in frames] == good
    assert counts.noise_bytes > 0


def test_stream_mode_keeps_an_incomplete_tail():
    good = b"".join(_frames(2))
    frames, used = scan(good[:-5], ScanCounts(), final=False)
    assert len(frames) == 1 and used == len(_frames(1)[0])


@settings(max_examples=300, deadline=None)
@given(junk=st.binary(max_size=64), pos=st.integers(0, 3))
def test_valid_frames_survive_any_junk_between_them(junk: bytes, pos: int):
    good = _frames(3)
    parts = list(good)
    parts.insert(pos, junk)
    frames, _ = scan(b"".join(parts), ScanCounts())
    raws = [f.raw for f in frames]
    # every valid frame comes out, in order (junk may, rarely, hold a valid frame itself)
    it = iter(raws)
    assert all(any(r == g for r in it) for g in good)


# -- issue 11: a datagram of fake headers costs what noise of its size costs ---------------


def _attacks(n: int = 1400) -> dict[str, bytes]:
    hb_v1 = bytes([0xFE, 0x09, 0, 1, 1, 0]) + bytes(11)  # v1 HEARTBEAT header, bad CRC
    return {
        "all_fe": b"\xfe" * n,  # every byte a v1 header of a 254-byte known message
        "fd01": b"\xfd\x01" * (n // 2),
        "v1_heartbeats": (hb_v1 * (n // len(hb_v1) + 1))[:n],
    }


def test_fake_header_datagrams_are_cut_short_within_the_failure_budget():
    from bridges.codec import failed_budget

    for name, data in _attacks().items():
        counts = ScanCounts()
        frames, used = scan(data, counts)
        assert frames == [] and used == len(data), name
        assert counts.cut_short == 1, name
        assert counts.bad_crc + counts.unknown <= failed_budget(len(data)), name
        assert counts.noise_bytes == len(data), name


def test_random_noise_and_valid_traffic_are_never_cut_short():
    from bridges.emulator import EmulatorConfig, Swarm

    rng = np.random.default_rng(9)
    cut = 0
    for _ in range(2000):
        counts = ScanCounts()
        scan(rng.bytes(1472), counts)
        cut += counts.cut_short
    assert cut == 0
    for dg in Swarm(EmulatorConfig(robots=25, seed=9)).datagrams(2.0):
        counts = ScanCounts()
        frames, _ = scan(dg.data, counts)
        assert counts.cut_short == 0 and frames
