"""Signing keys from files and environment variables."""

import pytest

from bridges.errors import SigningError
from bridges.signing import load_key

KEY = bytes(range(32))


def test_key_from_raw_file_hex_file_and_env(tmp_path, monkeypatch):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex() + "\n")
    monkeypatch.setenv("DCL_KEY", KEY.hex())
    assert load_key(raw) == load_key(hexf) == load_key(env="DCL_KEY") == KEY
    assert load_key() is None


def test_bad_keys_are_clear_errors(tmp_path, monkeypatch):
    short = tmp_path / "short.key"
    short.write_bytes(b"abc")
    with pytest.raises(SigningError, match="32 raw bytes or 64 hex"):
        load_key(short)
    with pytest.raises(SigningError, match="cannot read"):
        load_key(tmp_path / "missing.key")
    monkeypatch.delenv("NO_SUCH_KEY", raising=False)
    with pytest.raises(SigningError, match="not set"):
        load_key(env="NO_SUCH_KEY")
