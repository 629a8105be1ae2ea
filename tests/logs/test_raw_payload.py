"""The /mavlink/raw payload read without json: the same values as json + base64, and None
(decode it as JSON) for every other form of the same message."""

import binascii
import json

import numpy as np
import pytest

from logs import schemas as s


@pytest.mark.parametrize("link", ["udpin:127.0.0.1:14550", "tcp:[::1]:5760", 'odd "name"\\', "é"])
def test_what_the_recorder_writes_reads_back_as_json_would(link):
    rng = np.random.default_rng(0)
    for n in (0, 1, 2, 3, 30, 1472):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        payload = s.encode_raw(1_700_000_000_123_456_789 + n, link, data)
        p = json.loads(payload)
        want = (p["t_ns"], p["link"], binascii.a2b_base64(p["data_b64"], strict_mode=True))
        got = s.decode_raw_written(payload)
        assert got is None or got == want
        if "\\" not in json.dumps(link):
            assert got == want


@pytest.mark.parametrize(
    "payload",
    [
        b'{"t_ns": 5,"link":"u","data_b64":"AAE="}',
        b'{"link":"u","t_ns":5,"data_b64":"AAE="}',
        b'{"t_ns":05,"link":"u","data_b64":"AAE="}',
        b'{"t_ns":-5,"link":"u","data_b64":"AAE="}',
        b'{"t_ns":5,"link":"u\\"v","data_b64":"AAE="}',
        b'{"t_ns":5,"link":"u","data_b64":"AAE"}',
        b'{"t_ns":5,"link":"u","data_b64":"AA E="}',
        b'{"t_ns":5,"link":"u","data_b64":"AAE=","extra":1}',
        b'{"t_ns":5,"link":"\xff","data_b64":"AAE="}',
    ],
)
def test_any_other_form_is_left_to_json(payload):
    assert s.decode_raw_written(payload) is None
