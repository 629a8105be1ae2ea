"""Bearer-token guard: mutations always need the token; reads only if asked to."""

from __future__ import annotations

import hmac
from pathlib import Path

from fastapi import HTTPException, Request, status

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


class TokenGuard:
    def __init__(self, token: str | None) -> None:
        self.token = token

    def __call__(self, request: Request) -> None:
        if self.token is None:
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                "this service has no API token configured; changes are disabled",
            )
        header = request.headers.get("authorization", "")
        scheme, _, given = header.partition(" ")
        if scheme.lower() != "bearer" or not hmac.compare_digest(
            given.strip().encode(), self.token.encode()
        ):
            raise HTTPException(
                status.HTTP_401_UNAUTHORIZED,
                "missing or wrong bearer token",
                headers={"WWW-Authenticate": "Bearer"},
            )


class OpenRead:
    def __call__(self, request: Request) -> None:
        return None
