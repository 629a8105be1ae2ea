"""The npm readers in tests/js (`@mcap/core`, `@foxglove/schemas`), run with Debian's node.

Without node a developer's run skips these tests; under CI (CI set) it fails, so that a
machine missing what `make debian-tools` installs cannot pass without the third-party check."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

JS = Path(__file__).resolve().parents[1] / "js"


def node_for(package: str) -> str:
    """The node executable, once `package` (e.g. "@mcap/core") is installed in tests/js."""
    node = shutil.which("node")
    if node is None:
        why = "node is not installed (Debian: apt-get install nodejs npm; `make debian-tools`)"
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)
    if not (JS / "node_modules" / package).is_dir():
        pytest.fail("npm tools missing: run `make node-tools` (npm ci in tests/js)")
    return node
