"""MAVLink 2 signing keys: 32 bytes from a file or an environment variable.

A key file holds either the 32 raw bytes or 64 hex digits (whitespace ignored); an
environment variable holds 64 hex digits. Signing timestamps count 10 us since 2015-01-01.
"""

from __future__ import annotations

import os
from pathlib import Path

from bridges.errors import SigningError

KEY_LEN = 32
EPOCH_2015_NS = 1_420_070_400 * 10**9


def parse_key(data: bytes, where: str) -> bytes:
    """The 32-byte key in `data` (raw or 64 hex digits); `where` names the source in errors."""
    if len(data) == KEY_LEN:
        return bytes(data)
    text = data.strip()
    if len(text) == 2 * KEY_LEN:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (ValueError, UnicodeDecodeError):
            pass
    raise SigningError(
        f"{where}: a signing key must be 32 raw bytes or 64 hex digits, got {len(data)} bytes"
    )


def load_key(path: str | Path | None = None, env: str | None = None) -> bytes | None:
    """The key from file `path` or environment variable `env` (file wins); None if neither."""
    if path is not None:
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise SigningError(f"cannot read signing key file {p}: {exc.strerror}") from None
        return parse_key(data, str(p))
    if env is not None:
        value = os.environ.get(env)
        if value is None:
            raise SigningError(f"environment variable {env} (signing key) is not set")
        return parse_key(value.encode(), f"${env}")
    return None


def timestamp_from_unix_ns(unix_ns: int) -> int:
    """A signing timestamp (10 us units since 2015-01-01 UTC) from UNIX time in ns."""
    return max(0, (unix_ns - EPOCH_2015_NS) // 10_000)
