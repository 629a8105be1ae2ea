"""The API's security settings as one value, and the checks built from them.

- Bearer token: changes always need it; reads only with `protect_reads`. Compared in
  constant time (REST header and WebSocket alike).
- Host allow-list (DNS rebinding): a request whose `Host` is not listed gets a 400. Entries:
  a name (any port: `localhost`), a name with a port (`gcs.lan:8000`), a wildcard domain
  (`*.lan`) or `*` (no check). Loopback names by default.
- WebSocket `Origin`: a browser page may stream only from its own origin (the same
  host:port as `Host`) or from a listed origin (`https://console.lan:8443`, or `*`); no
  `Origin` header is a non-browser client and allowed.
- Request bodies above `max_body_bytes` are refused with a 413 (see `api.middleware`).
"""

from __future__ import annotations

import hmac
from dataclasses import dataclass, field
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Depends, HTTPException, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from dcl_gcs.errors import ConfigError

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
DEFAULT_MAX_BODY_BYTES = 64 * 1024


@dataclass(frozen=True)
class ApiSecurity:
    """token: the bearer token (None: changes are disabled, 403); protect_reads: reads need
    it too; allowed_hosts / allowed_origins: see the module's docstring; max_body_bytes:
    the largest request body accepted."""

    token: str | None = field(default=None, repr=False)
    protect_reads: bool = False
    allowed_hosts: tuple[str, ...] = LOOPBACK_HOSTS
    allowed_origins: tuple[str, ...] = ()
    max_body_bytes: int = DEFAULT_MAX_BODY_BYTES

    def __post_init__(self) -> None:
        if self.protect_reads and not self.token:
            raise ConfigError("protected reads need an API token (--token or --token-file)")
        if self.max_body_bytes < 1:
            raise ConfigError(
                f"the request body limit must be >= 1 byte, got {self.max_body_bytes}"
            )
        if not self.allowed_hosts or any(not h.strip() for h in self.allowed_hosts):
            raise ConfigError("allowed hosts must be non-empty names (or * for any)")

    def host_allowed(self, host_header: str) -> bool:
        """Whether a request's Host header names this service."""
        host, port = split_host(host_header)
        if not host:
            return "*" in self.allowed_hosts
        for entry in self.allowed_hosts:
            want = entry.strip().lower()
            if want == "*":
                return True
            want_host, want_port = split_host(want)
            if want_port is not None and (want_host, want_port) == (host, port):
                return True
            if want_port is None and (
                want_host == host or (want_host.startswith("*.") and host.endswith(want_host[1:]))
            ):
                return True
        return False

    def origin_allowed(self, origin: str | None, host_header: str) -> bool:
        """Whether a WebSocket handshake's Origin may stream (None: not a browser)."""
        if origin is None:
            return True
        given = origin.strip().lower().rstrip("/")
        if any(o.strip().lower().rstrip("/") in ("*", given) for o in self.allowed_origins):
            return True
        parts = urlsplit(given)
        same = parts.netloc == host_header.strip().lower()
        return parts.scheme in ("http", "https") and same and self.host_allowed(host_header)


def is_loopback(bind_host: str) -> bool:
    """Whether the HTTP server's bind address is reachable from this machine only (the
    composition root protects reads by default otherwise)."""
    import ipaddress

    name = bind_host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def default_allowed_hosts(bind_host: str) -> tuple[str, ...]:
    """Loopback names, plus the bind address itself when it is one address (a wildcard
    bind such as 0.0.0.0 names no host: the operator lists the names clients use)."""
    import ipaddress

    name = bind_host.strip().strip("[]").lower()
    try:
        ip = ipaddress.ip_address(name)
    except ValueError:
        return (*LOOPBACK_HOSTS, name) if name and name not in LOOPBACK_HOSTS else LOOPBACK_HOSTS
    if ip.is_unspecified or ip.is_loopback:
        return LOOPBACK_HOSTS
    return (*LOOPBACK_HOSTS, f"[{ip}]" if ip.version == 6 else str(ip))


def split_host(value: str) -> tuple[str, int | None]:
    """'Name:port', '[v6]:port' or a bare name -> (lower-case name, port or None).
    A malformed port gives ('', None), which no entry but `*` matches."""
    text = value.strip().lower()
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            return "", None
        host, rest = text[: end + 1], text[end + 1 :]
    else:
        host, sep, port_text = text.partition(":")
        rest = ":" + port_text if sep else ""
    if not rest:
        return host, None
    if not (rest.startswith(":") and rest[1:].isdigit() and len(rest) <= 6):
        return "", None
    return host, int(rest[1:])


def token_matches(given: str | None, token: str | None) -> bool:
    """Constant-time comparison (no timing leak of how much of the token was right)."""
    if given is None or token is None:
        return False
    return hmac.compare_digest(given.encode(), token.encode())


bearer = HTTPBearer(
    auto_error=False,
    description="the service's API token (`serve --token` or `--token-file`)",
)


class TokenGuard:
    """A route dependency: 403 without a configured token, 401 for a missing or wrong one.
    Declares the Bearer scheme on its routes in the OpenAPI document."""

    def __init__(self, token: str | None) -> None:
        self.token = token

    def __call__(
        self, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]
    ) -> None:
        if self.token is None:
            raise HTTPException(
                status.HTTP_403_FORBIDDEN,
                "this service has no API token configured; changes are disabled",
            )
        given = None if credentials is None else credentials.credentials.strip()
        if not token_matches(given, self.token):
            raise HTTPException(
                status.HTTP_401_UNAUTHORIZED,
                "missing or wrong bearer token",
                headers={"WWW-Authenticate": "Bearer"},
            )


class OpenRead:
    """A route dependency that lets every request through (reads without protect_reads)."""

    def __call__(self) -> None:
        return None
