"""Loading the API token (the guard that checks it is in `api.security`)."""

from __future__ import annotations

from pathlib import Path

from dcl_gcs.errors import ConfigError


def load_token(value: str | None = None, file: str | Path | None = None) -> str | None:
    """The token from a literal value or a file (first line); None if neither is given."""
    if file:
        p = Path(file)
        try:
            text = p.read_text().strip()
        except OSError as exc:
            raise ConfigError(f"cannot read token file {p}: {exc.strerror}") from None
        if not text:
            raise ConfigError(f"token file {p} is empty")
        return text.splitlines()[0].strip()
    return value or None
