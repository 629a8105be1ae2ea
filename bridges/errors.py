"""The bridge's errors (children of dcl_gcs.errors.DclError).

DclError
└── BridgeError          anything the MAVLink bridge refuses
    ├── LinkError        a bad connection string, or a link that cannot be opened
    └── SigningError     a signing key that cannot be read or is not 32 bytes

Bad bytes on a link are never an error: they are counted (see bridges.ingest).
"""

from dcl_gcs.errors import ConfigError, DclError


class BridgeError(DclError):
    """Root of the bridge's errors."""


class LinkError(BridgeError, ConfigError):
    """A connection string that does not parse, or a link that cannot be opened."""


class SigningError(BridgeError, ConfigError):
    """A MAVLink 2 signing key that is missing, unreadable or not 32 bytes."""
