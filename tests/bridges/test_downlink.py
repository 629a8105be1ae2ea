"""Estimates go back as VISION_POSITION_ESTIMATE frames any MAVLink parser reads."""

import math

from pymavlink.dialects.v20 import common

from bridges.downlink import DownlinkEncoder, encode_estimate


def test_estimate_frame_decodes_with_stock_pymavlink():
    mav = common.MAVLink(None, 1, 1)
    msg = mav.parse_buffer(encode_estimate(7, 1.5, -2.25, 3_000_000_000))[0]
    assert msg.get_type() == "VISION_POSITION_ESTIMATE"
    assert (msg.x, msg.y, msg.z, msg.usec) == (1.5, -2.25, 0.0, 3_000_000)
    assert math.isnan(msg.covariance[0])
    assert msg.get_srcSystem() == 255


def test_an_encoder_advances_its_sequence():
    enc = DownlinkEncoder()
    mav = common.MAVLink(None, 1, 1)
    seqs = [mav.parse_buffer(enc.encode_estimate(2, 0.0, 0.0, k))[0].get_seq() for k in range(3)]
    assert seqs == [0, 1, 2]
